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
#include "ffit/kernel/control.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/parameters.h"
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
/// `surface` (a mesh's surface cut to the region, `region_of`), when it has a face with an area,
/// is what those queries measure the distance to (`Region::surface_faces`); else `geometry`'s points.
/// \throw InvalidArgument when the engine is not built.
/// `control`: its progress callback (the share of the set-up done) and thread limit (control.h).
/// \throw Interrupted when a stop is asked or the callback returns false.
Region prepare_region(const Geometry& geometry, const std::string& source = "region", Engine engine = Engine::cgal,
                      const Geometry* surface = nullptr, const CallControl& control = {});

/// Options of `fit_template`.
struct FitOptions {
  Direction direction = Direction::reverse;     ///< which objective is minimized
  int coarse_density = 5;                       ///< density of the first (low-density) stage
  int fine_density = 30;                        ///< density of the last stage
  int sigma_density = 60;                       ///< density of the dense T^I mesh for sigma and the report
  std::vector<double> lambda = {1.0, 0.5, 0.5}; ///< weight of the T^O term per stage
  double truncation = 3.0;                      ///< robust scale of the last stage, in noise levels
  std::size_t coarse_points = 1500;             ///< region points used in the first stage (a fixed subsample)
  std::size_t fine_points = 20000;              ///< region points used in the final stage (and the standard errors)
  /// Region points used in the fine (second) stage, at most `fine_points`: it only brings the
  /// coarse fit near the final optimum, which the final stage then reaches on `fine_points`
  /// (`fine_points` here too: the exhaustive schedule, each fine evaluation on every point).
  std::size_t fine_stage_points = 3000;
  /// Each stage's BFGS started from a Gauss-Newton estimate of the inverse Hessian at its start
  /// (the reverse direction; else from the stage before's). Off: it takes the type that is there
  /// to its optimum in a fifth of the evaluations, but takes the wrong types further too, and
  /// that changes answers at the edges (a ridge on the main job's step edge beats the flat base,
  /// a hole in a region half of other surfaces is lost); benchmarks/REPORT.md measures it.
  bool gauss_newton_start = false;
  /// In `recognize`: only the winner is measured exactly against its dense T^I; every other
  /// candidate could not win (its BIC is not below the winner's, or the flat base's), and its
  /// sigma and M(R, T^I) are of its own surface's first-order distances, its M(T^I, R) and
  /// M(T^O, R) over coarser meshes (`FitResult::stopped_early`),
  /// as are those of the fits a type's choice between two bases discards. `fit_template`
  /// measures its fit exactly whatever this says.
  bool stop_hopeless = true;
  int max_iterations = 200; ///< BFGS iterations per stage
  /// The engine of the exact measures (sigma, M(T^I, R) against the dense T^I); the region's
  /// own queries run on the engine it was prepared with.
  Engine engine = Engine::cgal;
  /// The points the decision scores every hypothesis on (`Score`): the region's points that are
  /// not isolated, every k-th of them where there are more.
  std::size_t score_points = 50000;
  /// The base the template sits on (docs/templates.md, "Bases"). Empty: chosen by the same
  /// information criterion. The region's base alone is fitted as a plane and as a cylinder, a
  /// sphere and a quadric; where the best curved one explains the points better than the plane,
  /// each type is fitted on the plane and on that curved base, and the better of the two kept.
  /// A type given: on that base only (a plane: the paper's fit, at its cost).
  std::optional<BaseType> base;
  /// The call's progress callback and thread limit (control.h): `fit_template` and `recognize`
  /// (which reads its `RecognizeOptions::fit`'s) report the share of their fits done, and throw
  /// `Interrupted` when the callback returns false.
  CallControl control;
};

/// Checks every option against its range (densities from 2 to 400, points and iterations at
/// least 1, weights and scales finite and positive, ...). `fit_template` and `recognize` call it.
/// \throw InvalidArgument naming the option, its value and its range.
void validate(const FitOptions& options);

/// How well a hypothesis (the flat base alone, or a fitted template on it) explains the region's
/// points: every hypothesis is scored on the same points with the same residual, the orthogonal
/// distance to its surface (a template continuing beyond its patch as its own base). The residuals
/// are a contaminated Gaussian, `(1 - e) N(r; 0, s^2) + e / L` (L the patch's size: stray points
/// spread over the region), with the noise s and the share e of stray points fitted to each
/// hypothesis by maximum likelihood; a void the template claims (a hole's) adds the Poisson
/// log-likelihood of the points found in it against those its base predicts there. The decision
/// is the Bayesian information criterion `BIC = -2 L + k ln n` (smaller wins; TRUST-NOTES.md).
struct Score {
  double log_likelihood = 0;      ///< L, all of it
  double void_log_likelihood = 0; ///< the part of L from the void against the base's points there (0 without a void)
  int parameters = 0;       ///< k, the hypothesis' free parameters (its noise and stray share, common to all, left out)
  std::size_t points = 0;   ///< n, the points scored
  double noise = 0;         ///< s at the optimum (world units)
  double contamination = 0; ///< e at the optimum
  double bic = 0;           ///< -2 L + k ln n
};

/// One standard error per parameter of a fit (world units; angles in degrees), from the sandwich
/// covariance of its M-estimator at the optimum (TRUST-NOTES.md): `center` the length of its
/// error where the surface fixes it (across a ridge's or step's axis and along the normal: such
/// a feature slides along its axis), `normal` and `axis` the angles of theirs. A hole's rim (its
/// center in the plane, its turn, its radii) from where the plate's points end. Infinite where
/// the data does not bound it (the axis of a round bump; a length beyond ten patches, an angle
/// beyond 90 degrees).
struct StandardErrors {
  double center = 0; ///< length
  double normal = 0; ///< degrees
  double axis = 0;   ///< degrees
  Eigen::VectorXd
      intrinsic; ///< one per intrinsic parameter, in the kind's order (0 for one held fixed: a sheet's depth)
};

/// A note on a fit that a person should read before believing its numbers.
struct FitWarning {
  /// "at_bound" (a parameter at or near a bound of its map), "leaves_region" (the footprint
  /// reaches the edge of the data), "low_support" (few points on the feature), "not_converged",
  /// "noise_vs_curvature" (the noise beyond a quarter of the surface's smallest radius of
  /// curvature: the parameters may be biased beyond their errors), "base_not_fitted" (the curved
  /// base `FitOptions::base` names could not be fitted: the fit is on a plane), "other_surfaces"
  /// (a mesh's region with more than a quarter of its points off the feature, on other faces),
  /// "points_left_out" (points of the input detached from the region or thinned from a dense
  /// part of it: `Region::detached`, `Region::thinned`)
  std::string code;
  std::string message; ///< in words, with the numbers
};

/// The "points_left_out" warning of a region that left points of its input out (detached or
/// thinned), which every fit in it carries; none where it left none out.
std::optional<FitWarning> points_left_out(const Region& region);

/// One stage of a fit.
struct StageReport {
  std::string name;        ///< "coarse", "fine", "final", or "rim" (a hole's rim refinement, reverse direction)
  int density = 0;         ///< template density (0 for "rim")
  std::size_t points = 0;  ///< region points used
  double robust_scale = 0; ///< c of the robust loss (local units)
  double lambda = 0;       ///< the stage's weight of the T^O term
  double objective = 0;    ///< at the stage's optimum
  int iterations = 0;      ///< BFGS iterations
  int evaluations = 0;     ///< objective evaluations
  BfgsStatus status = BfgsStatus::converged; ///< why BFGS stopped
  double time_s = 0;                         ///< the stage's time
};

/// Where a fit's time went (seconds; `FitResult::time_s` is their sum with what is left: the
/// canonical form, the support, the verdict, the warnings). Of a fit chosen between two bases, the
/// sum of both fits'.
struct FitPhases {
  double start = 0;    ///< the automatic start (`start_template`) or the copy of the given one
  double stages = 0;   ///< the BFGS stages ("coarse", "fine", "final")
  double refine = 0;   ///< the type's refinement (a hole's rim)
  double measures = 0; ///< the measures: sigma, M(T^I, R), M(R, T^I), M(T^O, R) (against the dense T^I, or first-order:
                       ///< `FitResult::stopped_early`)
  double score = 0;    ///< the decision's score (`Score`) with the void's evidence
  double errors = 0;   ///< the standard errors
};

/// The result of one fit. Geometry is in world units.
struct FitResult {
  TemplateType type{};                      ///< the type fitted
  std::unique_ptr<FeatureTemplate> fitted;  ///< the fitted template, in world coordinates
  std::unique_ptr<FeatureTemplate> start;   ///< the automatic start, in world coordinates
  Direction direction = Direction::reverse; ///< the objective minimized
  double objective = 0;                     ///< the minimized objective (local units, as minimized)
  double sigma = 0; ///< robust sigma of the region's points against the dense T^I (world units; see `stopped_early`)
  double mdhd = 0;  ///< M(T^I, R), area-weighted over the dense T^I (world units)
  double mdhd_reverse =
      0; ///< M(R, T^I): mean over the points (isolated ones left out) of their exact distance (world units)
  double void_distance = 0;                  ///< M(T^O, R) for a hole (world units), else 0
  double robust_cap = 0;                     ///< the distance cap used in sigma (world units)
  int iterations = 0;                        ///< BFGS iterations, all stages
  int evaluations = 0;                       ///< objective evaluations, all stages
  bool converged = false;                    ///< the last stage converged (or stalled at its optimum)
  BfgsStatus status = BfgsStatus::converged; ///< of the last stage
  std::vector<StageReport> stages;           ///< the stages, in order (with a type's refinement)
  double plane_sigma = 0; ///< robust sigma of the region's points against its base plane (world units)
  /// The feature is there: its kind's verdict (`TemplateKind::judge`: by default its BIC below
  /// its base's alone, `score` against `base_score`), at most a quarter of the points left as
  /// strays (`Score::contamination`), and a size the data bounds (no infinite standard error on
  /// an intrinsic parameter short of its map's bound); false also when the template shrank to
  /// nothing, whose numbers are then the automatic start's. `recognize` chooses among the found
  /// candidates.
  bool found = true;
  std::string failure; ///< why not found ("" when found)
  Score score;         ///< the fitted template's score (the decision's measure)
  Score base_score; ///< its base's alone on the same points (the flat hypothesis: the best of the bases fitted alone)
  StandardErrors standard_errors;   ///< of the fitted parameters
  std::vector<FitWarning> warnings; ///< what to read before believing the numbers (empty: nothing)
  std::size_t support = 0;          ///< the region's points on the feature (`TemplateKind::supports`)
  double time_s = 0;                ///< the fit's time
  FitPhases phases;                 ///< where it went
  /// Its exact measures were skipped (`FitOptions::stop_hopeless`): its BIC was not below
  /// `stop_bound` (the recognition's winner's, or the flat base's alone), so it could not win;
  /// `sigma` and `mdhd_reverse` are then of the first-order distances to its own surface (the
  /// fit's residuals, the surface continued beyond its patch as its base), not to the dense T^I's
  /// mesh (which ends at the patch: points beyond it add their distance to its edge), and `mdhd`
  /// and `void_distance` are over its T^I and T^O sampled at the fine stages' density (`FitOptions::fine_density`,
  /// or `sigma_density` where that is lower).
  bool stopped_early = false;
  double stop_bound = 0; ///< the BIC it had to be below to win (when `stopped_early`)

  /// The fitted template's parameters as the struct of its type's parameters
  /// (`typed_parameters`; world units). \pre `fitted`.
  FeatureParameters parameters() const { return typed_parameters(*fitted); }
};

/// The automatic start of a type in the region (local units): its kind's start, with what the
/// region gave nothing to go on for (no point above the noise) set from the parameters' roles
/// (a start in the middle of the patch, a sixth of it wide, three noise levels high).
/// \throw InvalidArgument for a type not fitted in a region (a tube).
std::unique_ptr<FeatureTemplate> start_template(const Region& region, TemplateType type);

/// Fits a template of a type fitted in a region (`region_types()`)
/// to the region from the automatic start: the stages, the type's own term and refinement,
/// its canonical form, the measures, and its kind's verdict whether the feature is there.
FitResult fit_template(const Region& region, TemplateType type, const FitOptions& options = {});

/// The objective of one stage, as BFGS sees it, for tests: x = the template's parameters in the
/// start's frame, extents and depths through a logistic map onto their intervals and heights
/// through `tanh` (`ParameterMap`, by the kind's roles). Exposed so the gradient can be checked
/// against differences.
Objective stage_objective(const Region& region, const FeatureTemplate& start, const FitOptions& options, int stage,
                          Eigen::VectorXd& x0);

/// Which of `points` (world units) a fit explains: within three of its noise levels
/// (`Score::noise`) of its surface, the template continued beyond its patch as its own base (the
/// first-order distance its fit minimized); with `on_feature`, only those of them on the feature
/// itself (`FitResult::support`'s rule: a bump's footprint, a ridge's or step's band, a hole's
/// rim and wall). One flag a point, in their order; all 0 for a result without a template.
std::vector<char> explained_points(const std::vector<Vec3>& points, const FitResult& fit, bool on_feature = false);

/// Each of `points`' distance (world units) to a template's `T^I` digitized at `density`, exact
/// against its mesh (what `ffit fit --distances` writes), measured in a frame of the points where
/// their magnitude calls for one (frame.h), on `engine`.
std::vector<double> distances_to_template(const std::vector<Vec3>& points, const FeatureTemplate& t, int density = 60,
                                          Engine engine = Engine::cgal);

/// Options of `recognize`.
struct RecognizeOptions {
  /// The types fitted and compared; empty: every type of the registry fitted in a region
  /// (`region_types()`).
  std::vector<TemplateType> types;
  FitOptions fit; ///< the fits' options
  /// The winner is `ambiguous` when it is less than this far ahead of the runner-up in BIC
  /// (6: "strong" evidence on Kass and Raftery's scale, TRUST-NOTES.md).
  double ambiguity = 6;
};

/// How far the winner of a recognition is ahead, in BIC (each at least 0).
struct Margin {
  double runner_up = 0; ///< the next best hypothesis' BIC minus the winner's (infinite when there is none)
  std::optional<TemplateType> runner_up_type; ///< the next best hypothesis (none: the flat base)
  double none = 0;                            ///< the flat base's BIC minus the winner's (0 when the winner is none)
};

/// Algorithm 1 with a stated model-selection rule: every type fitted, and the hypothesis with the
/// smallest BIC (`Score`) chosen among the features that are there (`FitResult::found`) and the
/// flat base alone ("none").
struct Recognition {
  std::optional<TemplateType> type;  ///< the chosen type; none when no feature is there (`to_string`: "none")
  std::vector<FitResult> candidates; ///< one fit a type, in the order of the types
  double plane_sigma = 0;            ///< robust sigma of the points against the base plane (world units)
  Score none;                        ///< the flat base alone (the best of the bases fitted alone, `none_base`)
  /// The surface of the hypothesis without a feature (world units): `none_base` at `none_pose`
  /// (its center at the region's middle, its normal, its axis as `Base::angle` measures it).
  Base none_base;
  Pose none_pose; ///< where `none_base` is (world units)
  Margin margin;  ///< how far the winner is ahead
  /// the winner is less than `RecognizeOptions::ambiguity` ahead of the runner-up, or the region
  /// holds too few points for any choice (`warnings`: "too_few_points")
  bool ambiguous = false;
  /// What to read before believing the choice: "too_few_points" (fewer than ten points a free
  /// parameter of the largest hypothesis: `ambiguous`), "several_features" (the winner leaves a
  /// cluster of points unexplained, and without the winner's feature the region holds another,
  /// off it: the region holds more than one feature, the winner's fit describes one of them)
  std::vector<FitWarning> warnings;
  double time_s = 0; ///< the whole recognition's time
  /// the time the hypotheses without a feature (the bases alone) took; on more than one thread
  /// they are fitted beside the types' fits on the plane, so this overlaps theirs
  double nulls_s = 0;
};
/// Fits every type and chooses (see `Recognition`).
/// \throw InvalidArgument for a type not fitted in a region.
Recognition recognize(const Region& region, const RecognizeOptions& options = {});

/// A recognized type's name, or "none".
std::string to_string(const std::optional<TemplateType>& type);

} // namespace ffit
