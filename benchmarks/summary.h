// The targets a benchmark measures against: each program appends a line per target to
// the file named by FFIT_BENCH_SUMMARY (set by benchmarks/run), which puts them at the top of
// benchmarks/REPORT.md. Without the variable nothing is written.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace ffit::bench {

/// `what | measured unit | target unit | met or missed by how much`, a markdown table row.
inline void summary(const std::string& what, double measured, const std::string& unit, double target) {
  const char* path = std::getenv("FFIT_BENCH_SUMMARY");
  if (!path || !*path) return;
  char row[512];
  const std::string verdict =
      measured <= target ? "met" : "missed, " + std::to_string(measured / target).substr(0, 4) + " x the target";
  std::snprintf(row, sizeof row, "| %s | %.3g %s | %.3g %s | %s |\n", what.c_str(), measured, unit.c_str(), target,
                unit.c_str(), verdict.c_str());
  std::ofstream(path, std::ios::app) << row;
}

} // namespace ffit::bench
