/// \file
/// Small numeric helpers shared by the fitting and tracking code: order statistics of a sample
/// and elapsed time.
#pragma once

#include <chrono>
#include <string>
#include <vector>

namespace ffit {

/// The median (upper median for an even count) of `v`; 0 for an empty sample.
double median(std::vector<double> v);

/// The q-quantile of `v` (the element of rank floor(q (n - 1))); 0 for an empty sample.
double quantile(std::vector<double> v, double q);

/// Parses `text` whole as a finite decimal number (digits, an optional sign, point and exponent;
/// subnormal values included): no spaces, no hexadecimal, nothing after it. The one rule for
/// every number on ffit's command line, as its readers read numbers in files.
bool parse_decimal(const std::string& text, double& value);

/// Seconds of the steady clock since `start`.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

} // namespace ffit
