/// \file
/// Fitting a template to a region of a scan, and recognizing the feature it holds (the paper's
/// Algorithm 1). A fit starts from the region itself (robust base plane, moments of the points
/// above it, or the void in it), then minimizes the objective with BFGS in stages of growing
/// density and shrinking robust scale.
///
/// Objectives (FITTING-NOTES.md):
/// - `Direction::reverse` (the default): the mean over the region's points of Welsch's bounded
///   loss `c/2 (1 - exp(-d^2 / c^2))` of their distance d to `T^I` (data to template,
///   `M(R, T^I)`), plus the type's own term (a hole: minus `lambda` times the share of the patch
///   its `T^O` disk covers in void, each disk sample counting `min(D / tau, 1)`, D its distance to
///   the data, scaled by the loss's scale; then its rim refined).
/// - `Direction::forward`: the paper's `M(T^I, R) - lambda * M(T^O, R)` over the digitized
///   template against the region's points (kd-tree), distances capped at the robust scale for
///   `T^I` and at the template's size for `T^O`.
/// Both report `mdhd` = M(T^I, R) and `mdhd_reverse` = M(R, T^I) at the optimum.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/kernel/bfgs.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/region.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// Prepares a region: the points detached from it left out (`Region::detached`), normalization,
/// robust base plane (PCA refit on points within 3 MADs), patch, noise (MAD of local plane
/// residuals) and spacing, isolated-point flags, kd-tree.
/// \throw InvalidInput naming `source` when the region has fewer than 10 distinct points or is
///   collinear.
/// `engine` answers the region's distance queries (`Region::tree`, `inlier_tree`); its
/// neighbour statistics come from CGAL's kd-tree on either engine.
/// \throw InvalidArgument when the engine is not built.
Region prepare_region(const Geometry& geometry, const std::string& source = "region", Engine engine = Engine::cgal);

/// Options of `fit_template`.
struct FitOptions {
  Direction direction = Direction::reverse; ///< which objective is minimized
  int coarse_density = 5;                   ///< density of the first (low-density) stage
  int fine_density = 30;                    ///< density of the last stage
  int sigma_density = 60;                   ///< density of the dense T^I mesh for sigma and the report
  std::vector<double> lambda = {1.0, 0.5, 0.5}; ///< weight of the T^O term per stage
  double truncation = 3.0;                  ///< robust scale of the last stage, in noise levels
  std::size_t coarse_points = 1500;         ///< region points used in the first stage (a fixed subsample)
  std::size_t fine_points = 20000;          ///< region points used in the later stages
  int max_iterations = 200;                 ///< BFGS iterations per stage
  /// The engine of the exact measures (sigma, M(T^I, R) against the dense T^I); the region's
  /// own queries run on the engine it was prepared with.
  Engine engine = Engine::cgal;
  /// A bump or ridge is there (`FitResult::found`) if its sigma is below this fraction of the
  /// flat base plane's sigma.
  double plane_margin = 0.75;
  /// A hole is there if its T^O lies in a void the data surrounds: M(T^O, R) at least this
  /// fraction of its minor radius, and its sigma at most the plane's over `plane_margin`.
  double void_fraction = 0.25;
};

/// One stage of a fit.
struct StageReport {
  std::string name;         ///< "coarse", "fine", "final", or "rim" (a hole's rim refinement, reverse direction)
  int density = 0;          ///< template density (0 for "rim")
  std::size_t points = 0;   ///< region points used
  double robust_scale = 0;  ///< c of the robust loss (local units)
  double lambda = 0; ///< the stage's weight of the T^O term
  double objective = 0;     ///< at the stage's optimum
  int iterations = 0; ///< BFGS iterations
  int evaluations = 0; ///< objective evaluations
  BfgsStatus status = BfgsStatus::converged; ///< why BFGS stopped
  double time_s = 0; ///< the stage's time
};

/// The result of one fit. Geometry is in world units.
struct FitResult {
  TemplateType type = TemplateType::bump; ///< the type fitted
  std::unique_ptr<FeatureTemplate> fitted; ///< the fitted template, in world coordinates
  std::unique_ptr<FeatureTemplate> start;  ///< the automatic start, in world coordinates
  Direction direction = Direction::reverse; ///< the objective minimized
  double objective = 0;     ///< the minimized objective (local units, as minimized)
  double sigma = 0;         ///< robust sigma of the region's points against the dense T^I (world units)
  double mdhd = 0;          ///< M(T^I, R), area-weighted over the dense T^I (world units)
  double mdhd_reverse = 0;  ///< M(R, T^I): mean over the points (isolated ones left out) of their exact distance (world units)
  double void_distance = 0; ///< M(T^O, R) for a hole (world units), else 0
  double robust_cap = 0;    ///< the distance cap used in sigma (world units)
  int iterations = 0; ///< BFGS iterations, all stages
  int evaluations = 0; ///< objective evaluations, all stages
  bool converged = false; ///< the last stage converged (or stalled at its optimum)
  BfgsStatus status = BfgsStatus::converged; ///< of the last stage
  std::vector<StageReport> stages; ///< the stages, in order (with a type's refinement)
  double plane_sigma = 0;   ///< robust sigma of the region's points against its base plane (world units)
  /// The feature is there (Algorithm 1's null hypothesis rejected, FitOptions::plane_margin and
  /// void_fraction); false also when the template shrank to nothing, whose numbers are then the
  /// automatic start's. `recognize` chooses among the found candidates.
  bool found = true;
  std::string failure;      ///< why not found ("" when found)
  double time_s = 0; ///< the fit's time
};

/// The automatic start of a type in the region (local units): its kind's start, with what the
/// region gave nothing to go on for (no point above the noise) set from the parameters' roles
/// (a start in the middle of the patch, a sixth of it wide, three noise levels high).
/// \throw InvalidArgument for a type not fitted in a region (a tube).
std::unique_ptr<FeatureTemplate> start_template(const Region& region, TemplateType type);

/// Fits a template of a type fitted in a region (bump, ridge, hole, step: `region_types()`)
/// to the region from the automatic start: the stages, the type's own term and refinement,
/// its canonical form, the measures, and its kind's verdict whether the feature is there.
FitResult fit_template(const Region& region, TemplateType type, const FitOptions& options = {});

/// The objective of one stage, as BFGS sees it, for tests: x = the template's parameters in the
/// start's frame, extents and depths through a logistic map onto their intervals and heights
/// through `tanh` (`ParameterMap`, by the kind's roles). Exposed so the gradient can be checked
/// against differences.
Objective stage_objective(const Region& region, const FeatureTemplate& start, const FitOptions& options,
                          int stage, Eigen::VectorXd& x0);

/// Options of `recognize`.
struct RecognizeOptions {
  /// The types fitted and compared; empty: every type of the registry fitted in a region
  /// (`region_types()`: bump, ridge, hole, step).
  std::vector<TemplateType> types;
  FitOptions fit; ///< the fits' options
  /// A feature is recognized only if its sigma is below this fraction of the flat plane's sigma
  /// (it replaces `fit.plane_margin`).
  double plane_margin = 0.75;
  /// A hole is recognized only if its T^O lies in a void: M(T^O, R) at least this fraction of
  /// its minor radius (it replaces `fit.void_fraction`).
  double void_fraction = 0.25;
};

/// Algorithm 1: fit every type, pick the smallest sigma among the features that are there
/// (`FitResult::found`), with a flat null hypothesis ("none" when none is).
struct Recognition {
  std::optional<TemplateType> type; ///< the chosen type; none when no feature is there (`to_string`: "none")
  std::vector<FitResult> candidates; ///< one fit a type, in the order of the types
  double plane_sigma = 0;          ///< robust sigma of the points against the base plane (world units)
  double time_s = 0; ///< the whole recognition's time
};
/// Fits every type and chooses (see `Recognition`).
Recognition recognize(const Region& region, const RecognizeOptions& options = {});

/// A recognized type's name, or "none".
std::string to_string(const std::optional<TemplateType>& type);

} // namespace ffit
