/// \file
/// The JSON reports of fits, recognitions and tracks (INTERFACE.md): written by the library as the
/// `ffit` tool writes them (the tool adds its region's and input's description), and read back
/// (a report of `fit`, `recognize` or `extend` as the feature it describes, the input of an edit).
#pragma once

#include <cmath>
#include <memory>
#include <string>

#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/templates/templates.h"

namespace ffit {

/// Refuses a JSON value (an `nlohmann::json`, or any type with its interface) that holds a number
/// that is not finite, which JSON would write as null (the numbers a report means to leave open,
/// an unbounded standard error, are null already). The reports below call it, and so does the
/// `ffit` tool on what it adds to them. \throw Overflow naming the number's place (`key` and the
/// path below it).
template <class Json>
void check_finite(const Json& j, const std::string& key = "") {
  if (j.is_number_float() && !std::isfinite(j.template get<double>()))
    throw Overflow(
        "the result's '" + key +
        "' is not a finite number (the input's numbers overflow what ffit computes in doubles); nothing written");
  if (j.is_object())
    for (const auto& [k, v] : j.items()) check_finite(v, key.empty() ? k : key + "." + k);
  if (j.is_array())
    for (std::size_t i = 0; i < j.size(); ++i) check_finite(j[i], key + "[" + std::to_string(i) + "]");
}

/// A fit as JSON (INTERFACE.md's report of `ffit fit`, without its `region` and `input`): the
/// template's type, parameters by their names, patch, start, measures, stages, standard errors,
/// warnings, base, evidence and times. \throw Overflow for a number that is not finite (JSON
/// would write it as null; the numbers a report leaves open, an unbounded error, are null).
std::string fit_report(const FitResult& fit);

/// A recognition as JSON (`ffit recognize`'s report without `region`, `input`, `read_time_s` and
/// `region_time_s`): the type, every candidate as `fit_report` writes it, the margins, the base
/// alone. \throw Overflow as `fit_report`.
std::string recognition_report(const Recognition& recognition);

/// A track as JSON (`ffit extend`'s report without `region` and `input`): its steps, why it
/// ended each way, its branches and junctions. \throw Overflow as `fit_report`.
std::string track_report(const Track& track, Estimator estimator);

/// What a report describes: a template with its patch (a fit, or the type a recognition chose),
/// or a track.
struct FittedFeature {
  std::unique_ptr<FeatureTemplate> single; ///< the template (world units); null for a track
  Track track;                             ///< the track (when `is_track`)
  bool is_track = false;                   ///< whether the report is a track's
  /// Whether the fit found its feature (`found`; true in reports that do not say).
  bool found = true;
  /// The scan the report was made from (its `input`); an empty fingerprint when the report does
  /// not say (reports of ffit before 0.1.1).
  struct Source {
    std::string file;        ///< the input file's name as given
    std::string fingerprint; ///< its contents' fingerprint
    std::size_t points = 0;  ///< its points
  } source;                  ///< the scan the report was made from
  /// The point spacing of the region the feature was fitted in (the report's `region.spacing`;
  /// 0 where it gives none): a width below it is no measurement, and `deform` refuses to scale it.
  double spacing = 0;
};

/// The most steps a report may hold (`parse_report` refuses more): a track of ffit's, 100,000
/// steps each way of its start (`TrackOptions::max_steps`' bound) and the start.
constexpr std::size_t max_report_steps = 200001;

/// Reads the report at `path`. \throw InvalidInput naming `path` and what is missing or wrong,
/// a file of more than 256 MB (from its size, before reading), or more than `max_report_steps`
/// steps. \throw Interrupted when a stop is asked while it is read.
FittedFeature read_report(const std::string& path);

/// The same from a report's text; `source` names it in messages.
FittedFeature parse_report(const std::string& text, const std::string& source);

} // namespace ffit
