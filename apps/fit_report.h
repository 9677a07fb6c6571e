// Reading back the JSON report of `ffit fit`, `recognize` or `extend` (the input of `ffit deform`).
// Shared by the command-line tool and the fuzz target that feeds it arbitrary bytes.
#pragma once

#include <memory>
#include <string>

#include "ffit/extend/track.h"
#include "ffit/templates/templates.h"

namespace ffit::cli {

/// What a fit report describes: a template with its patch (`fit`, or the type `recognize` chose),
/// or a track (`extend`).
struct FittedFeature {
  std::unique_ptr<FeatureTemplate> single;
  Track track;
  bool is_track = false;
  /// Whether the fit found its feature (`found`; true in reports that do not say).
  bool found = true;
  /// The scan the report was made from (its `input`); an empty fingerprint when the report does
  /// not say (reports of ffit before 0.1.1).
  struct Source {
    std::string file, fingerprint;
    std::size_t points = 0;
  } source;
};

/// Reads the report at `path`. \throw InvalidInput naming `path` and what is missing or wrong.
FittedFeature read_fit(const std::string& path);

/// The same from the report's text; `path` names it in messages.
FittedFeature parse_fit(const std::string& text, const std::string& path);

} // namespace ffit::cli
