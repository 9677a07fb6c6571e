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

double median_in_place(std::vector<double>& v) {
  if (v.empty()) return 0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double quantile_in_place(std::vector<double>& v, double q) {
  if (v.empty()) return 0;
  const auto k = static_cast<std::ptrdiff_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

bool parse_decimal(const std::string& text, double& value) {
  const char* begin = text.data();
  const char* const end = begin + text.size();
  if (begin != end && *begin == '+') ++begin; // std::from_chars takes no '+'
  if (begin == end || *begin == '+' || (*begin == '-' && end - begin > 1 && begin[1] == '+')) return false;
  const auto [stop, ec] = std::from_chars(begin, end, value);
  return ec == std::errc() && stop == end && std::isfinite(value);
}

} // namespace ffit
