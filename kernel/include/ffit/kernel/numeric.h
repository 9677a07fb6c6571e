/// \file
/// Small numeric helpers shared by the fitting and tracking code: order statistics of a sample
/// and elapsed time.
#pragma once

#include <chrono>
#include <vector>

namespace ffit {

/// The median (upper median for an even count) of `v`; 0 for an empty sample.
double median(std::vector<double> v);

/// The q-quantile of `v` (the element of rank floor(q (n - 1))); 0 for an empty sample.
double quantile(std::vector<double> v, double q);

/// Seconds of the steady clock since `start`.
inline double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

} // namespace ffit
