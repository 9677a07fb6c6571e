/// \file
/// Every feature of a whole scan, with no region and no start given (`ffit detect`).
///
/// Candidates are proposed where no local base explains the scan: on a screening sample of the
/// scan's points, robust quadric height fields are fitted about centres at several scales, and a
/// point that none of the fits about it explains (beyond `DetectOptions::threshold` of their
/// noise levels) is off its base. The connected parts of those points, each at the largest scale
/// that sees it whole (three times its extent or more; the largest scales are taken first, so
/// that a feature's fragments at smaller ones are claimed by then), and the parts of the scan's
/// border that enclose a void (a hole in a sheet, a mesh's boundary loop), are the candidates.
/// Each is recognized in a sphere about it, then again in the region the rule of
/// docs/accuracy.md draws about what the first recognition found (a sphere of twice its
/// footprint about its centre), so that the answer is the one a region drawn by that rule gives.
/// A feature is kept when the second recognition agrees on its type; each point is labelled by
/// at most one feature, the first to explain it (candidates are taken largest first), and a
/// candidate whose points a kept feature explains already is not tried. A ridge or a step is
/// continued straight along its axis as far as the scan follows it. docs/detect.md says more.
#pragma once

#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "ffit/distance/engine.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// Options of `detect`.
struct DetectOptions {
  /// The types recognized in each candidate's region (empty: every type fitted in a region).
  std::vector<TemplateType> types;
  /// The options of each recognition's fits (their `control` is not used: `control` below is the
  /// whole call's).
  FitOptions fit;
  /// Points of the scan the candidates are proposed on (a sample of them where the scan has more;
  /// a mesh's surface sampled by area).
  std::size_t screen_points = 100000;
  /// A point is off its base where every local base fitted about it leaves it further than this
  /// many of that base's noise levels.
  double threshold = 5;
  /// Candidates recognized at most (the largest first).
  int max_candidates = 60;
  /// Progress and stop (the share of candidates tried) and the thread limit.
  CallControl control;
  /// Called after each candidate is tried, with it, the candidates tried so far and in all, and
  /// the features kept so far (a progress line); from the calling thread. Empty: not called.
  std::function<void(const struct DetectCandidate&, std::size_t tried, std::size_t total, std::size_t kept)>
      on_candidate;
};

/// One feature found.
struct DetectedFeature {
  int id = 0;               ///< its number, from 0, in the order found
  TemplateType type{};      ///< the type recognized
  FitResult fit;            ///< the recognized type's fit in `region`
  Margin margin;            ///< how far it was ahead of the other hypotheses there
  bool ambiguous = false;   ///< the recognition's `ambiguous`
  Roi region;               ///< the region it was fitted in (a sphere)
  std::string seed;         ///< what proposed it: "off_base" (points off their base) or "border" (a void)
  std::size_t labelled = 0; ///< the scan's points labelled with it
  /// A feature that slides along its axis (a ridge, a step: `TemplateKind::slides`) found again
  /// further along it: each further fit, in its own region (`piece_regions`), labels its points
  /// too. `fit` stays the first.
  std::vector<FitResult> pieces;
  std::vector<Roi> piece_regions; ///< the region of each of `pieces`
  /// A feature that slides along its axis, continued straight beyond its region as far as the
  /// scan follows it: the offsets along its axis (world units, signed) of the copies of its fit,
  /// each in a sphere of its region's radius, that explain at least half of the points on their
  /// footprint. They label their points too.
  std::vector<double> continued;
};

/// A candidate tried, and what became of it.
struct DetectCandidate {
  Roi region;             ///< the first region it was recognized in
  std::string seed;       ///< "off_base" or "border"
  std::size_t points = 0; ///< its screening points
  double scale = 0;       ///< the local bases' radius it was seen at (0 for a border)
  /// "feature", "none", "disagrees" (the second region's type differs), "explained" (a kept
  /// feature explains it), "duplicate", "piece" (a kept feature further along its axis) or
  /// "too_few_points"
  std::string outcome;
  int feature = -1; ///< the feature it gave (outcome "feature" or "piece"), else -1
};

/// What `detect` found.
struct Detection {
  std::vector<DetectedFeature> features; ///< in the order found
  std::vector<int> labels;               ///< per point of the scan: its feature's id, or -1 (the base)
  /// Points of the scan off every local base and on no feature (outliers, features not recognized).
  std::size_t unexplained = 0;
  std::vector<DetectCandidate> candidates; ///< every candidate, in the order tried
  std::size_t screened = 0;                ///< the screening sample's points
  double spacing = 0;                      ///< the screening sample's median spacing
  std::vector<double> scales;              ///< the local bases' radii
  double time_s = 0;                       ///< the whole call's time
};

/// Finds the features of a scan (a point set, or a mesh: its surface). `source` names the scan in
/// errors. `options.fit.engine` answers the fits' distance queries.
/// \throw InvalidInput naming `source` for a scan with fewer than `min_region_points` points.
/// \throw InvalidArgument for options out of range.
/// \throw Interrupted when a stop is asked or `options.control`'s callback returns false.
Detection detect(const Geometry& scan, const std::string& source, const DetectOptions& options = {});

/// A detection as JSON (INTERFACE.md's `detect` report without `input`): its features (each a fit
/// as `fit_report` writes it with `id`, `type`, `support`, `region`, `seed`, `margin`), the
/// candidates, `unexplained` and `time_s`. \throw Overflow as `fit_report`.
std::string detection_report(const Detection& detection);

} // namespace ffit
