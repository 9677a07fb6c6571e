/// \file
/// Small numeric helpers shared by the fitting and tracking code: order statistics of a sample
/// and elapsed time.
#pragma once

#include <chrono>
#include <string>
#include <vector>

#include "ffit/kernel/large_buffer.h"

namespace ffit {

/// The median (upper median for an even count) of `v`; 0 for an empty sample.
double median(std::vector<double> v);

/// The q-quantile of `v` (the element of rank floor(q (n - 1))); 0 for an empty sample.
double quantile(std::vector<double> v, double q);

/// `median` without the copy: `v` is reordered (its values stay). For large samples whose order
/// is not needed after: a copy of millions of values is a fresh allocation whose pages the
/// system must fault in.
double median_in_place(std::vector<double>& v);

/// `quantile` without the copy: `v` is reordered (its values stay), as `median_in_place`.
double quantile_in_place(std::vector<double>& v, double q);
/// `median_in_place` of a `LargeVector` (large_buffer.h).
double median_in_place(LargeVector<double>& v);
/// `quantile_in_place` of a `LargeVector` (large_buffer.h).
double quantile_in_place(LargeVector<double>& v, double q);

/// Parses `text` whole as a finite decimal number (digits, an optional sign, point and exponent;
/// subnormal values included): no spaces, no hexadecimal, nothing after it. The one rule for
/// every number on ffit's command line, as its readers read numbers in files.
bool parse_decimal(const std::string& text, double& value);

/// The quintic smoothstep: 0 below 0, 1 above 1, `x^3 (10 - 15 x + 6 x^2)` between (C2).
inline double smoothstep(double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  return x * x * x * (10 + x * (-15 + 6 * x));
}
/// The derivative of `smoothstep`.
inline double smoothstep_slope(double x) { return x <= 0 || x >= 1 ? 0 : 30 * x * x * (1 - x) * (1 - x); }

/// Seconds of the steady clock since `start`.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

} // namespace ffit
