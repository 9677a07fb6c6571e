// What every benchmark report states first: the machine, the compiler and flags, the date.
#pragma once

#include <algorithm>
#include <chrono>
#include <ctime>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

namespace ffit::bench {

inline std::string machine_name() {
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

/// The report's header lines (markdown list), FFIT_COMPILER and FFIT_CXX_FLAGS from CMake.
inline std::string header() {
  const std::time_t now = std::time(nullptr);
  char date[64];
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  std::ostringstream md;
  md << "- machine: " << machine_name() << ", " << std::thread::hardware_concurrency()
     << " hardware threads; one thread used\n"
     << "- compiler: " << FFIT_COMPILER << ", flags `" << FFIT_CXX_FLAGS << "`\n"
     << "- date: " << date << "\n";
  return md.str();
}

/// A time in seconds: a median with its quartiles.
struct Timing {
  double median = 0, q1 = 0, q3 = 0;
};
// The median and quartiles of a sample of times.
inline Timing quartiles(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  auto at = [&](double q) { return t[static_cast<std::size_t>(q * static_cast<double>(t.size() - 1))]; };
  return {at(0.5), at(0.25), at(0.75)};
}

/// Seconds for one run of `f`: the median of `repeats` runs after a warm-up, with quartiles.
inline Timing measure(const std::function<void()>& f, int repeats) {
  f();
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto start = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  return quartiles(std::move(t));
}

// Two pieces of work timed in alternation (a, b, a, b, ...), so that a drift of the machine's
// speed during the repeats weighs on both alike: their timings and the median of the ratios
// of each pair (b over a). `before`, where given, runs untimed before each pair (and the warm-up).
struct PairTiming {
  Timing a, b;
  double ratio = 0;
};
inline PairTiming measure_pair(const std::function<void()>& a, const std::function<void()>& b, int repeats,
                               const std::function<void()>& before = {}) {
  if (before) before();
  a(), b();
  std::vector<double> ta, tb, r;
  for (int i = 0; i < repeats; ++i) {
    if (before) before();
    const auto t0 = std::chrono::steady_clock::now();
    a();
    const auto t1 = std::chrono::steady_clock::now();
    b();
    const auto t2 = std::chrono::steady_clock::now();
    ta.push_back(std::chrono::duration<double>(t1 - t0).count());
    tb.push_back(std::chrono::duration<double>(t2 - t1).count());
    r.push_back(tb.back() / ta.back());
  }
  return {quartiles(std::move(ta)), quartiles(std::move(tb)), quartiles(std::move(r)).median};
}

} // namespace ffit::bench
