// What every benchmark report states first: the machine, the compiler and flags, the date.
#pragma once

#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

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

} // namespace ffit::bench
