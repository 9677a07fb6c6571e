// Reading back the JSON report of `ffit fit`, `recognize` or `extend` (the input of `ffit deform`):
// the library's (ffit/extend/report.h), under the names the tool and its fuzz target use.
#pragma once

#include <string>

#include "ffit/extend/report.h"

namespace ffit::cli {

/// What a fit report describes (`ffit::FittedFeature`).
using FittedFeature = ffit::FittedFeature;

/// Reads the report at `path` (`ffit::read_report`).
inline FittedFeature read_fit(const std::string& path) { return ffit::read_report(path); }

/// The same from the report's text (`ffit::parse_report`).
inline FittedFeature parse_fit(const std::string& text, const std::string& path) {
  return ffit::parse_report(text, path);
}

} // namespace ffit::cli
