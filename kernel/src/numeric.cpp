#include "ffit/kernel/numeric.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstddef>

namespace ffit {

// Defined out of line: as inline functions in the header, GCC 12 warned falsely
// (-Wfree-nonheap-object) about the copied vector in prepare_region.
double median(std::vector<double> v) { return median_in_place(v); }

double quantile(std::vector<double> v, double q) { return quantile_in_place(v, q); }

namespace {

double median_of(double* first, double* last) {
  if (first == last) return 0;
  double* const mid = first + (last - first) / 2;
  std::nth_element(first, mid, last);
  return *mid;
}

double quantile_of(double* first, double* last, double q) {
  if (first == last) return 0;
  double* const k =
      first + static_cast<std::ptrdiff_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(last - first - 1));
  std::nth_element(first, k, last);
  return *k;
}

} // namespace

double median_in_place(std::vector<double>& v) { return median_of(v.data(), v.data() + v.size()); }
double quantile_in_place(std::vector<double>& v, double q) { return quantile_of(v.data(), v.data() + v.size(), q); }
double median_in_place(LargeVector<double>& v) { return median_of(v.data(), v.data() + v.size()); }
double quantile_in_place(LargeVector<double>& v, double q) { return quantile_of(v.data(), v.data() + v.size(), q); }

bool parse_decimal(const std::string& text, double& value) {
  const char* begin = text.data();
  const char* const end = begin + text.size();
  if (begin != end && *begin == '+') ++begin; // std::from_chars takes no '+'
  if (begin == end || *begin == '+' || (*begin == '-' && end - begin > 1 && begin[1] == '+')) return false;
  const auto [stop, ec] = std::from_chars(begin, end, value);
  return ec == std::errc() && stop == end && std::isfinite(value);
}

} // namespace ffit
