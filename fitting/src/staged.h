// The pieces of a staged fit that its files share (internal to fitting/): the robust loss, the
// stages' setup, one stage's objective as BFGS sees it, and the measures against a flat plane.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "ffit/distance/distance.h"
#include "ffit/fitting/fit.h"
#include "ffit/templates/kind.h"

namespace ffit::staged {

// Welsch's bounded robust loss in length units: `c/2 (1 - exp(-d^2 / c^2))`, about d^2 / (2c) for
// |d| << c (least squares, efficient under Gaussian noise), tending to c/2; the pull of a point
// (the derivative) falls off beyond c. (An L1-like loss `c (1 - exp(-|d| / c))` was used before:
// it left noise-dependent biases of up to 2.6% in bump heights and radii on the generated suite
// at 1% noise, against 1.0% for this one.)
struct RobustLoss {
  double c = 1;
  // the loss at d, returned, and its derivative `exp(-d^2 / c^2) d / c` into `slope`
  double value_and_derivative(double d, double& slope) const {
    const double e = std::exp(-d * d / (c * c));
    slope = e * d / c;
    return 0.5 * c * (1 - e);
  }
  // the derivative over d: a point's weight in iteratively reweighted least squares
  double weight(double d) const { return std::exp(-d * d / (c * c)) / c; }
};

struct StageSetup {
  int density = 5;
  std::size_t points = 1500;
  double scale = 1;
  double lambda = 1;
};

StageSetup stage_setup(const Region& region, const FitOptions& o, int stage);

constexpr int stage_count = 3;

// A part of a template as a triangle soup: its samples evaluated, the layout's faces (what
// `digitize` would turn into a Surface_mesh, in the same vertex and face order).
Geometry part_geometry(const FeatureTemplate& t, const PartLayout& part);

// The patch of a template with one. \throw InvalidArgument for one without (a tube).
const Patch& patch_of(const FeatureTemplate& t);

// The objective of one stage, in the start frame (the start's pose is the identity there): the
// distance term of the direction, and the type's own term (a hole's void).
class StageObjective {
 public:
  StageObjective(const Region& region, const FeatureTemplate& start_local, const FitOptions& o, int stage);

  Eigen::VectorXd x0() const { return map_.to_x(tmpl_->parameters()); }
  const StageSetup& setup() const { return setup_; }
  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad);
  // A Gauss-Newton estimate of the inverse Hessian at x (BFGS's start), from the reverse term alone
  // (each point weighted by `RobustLoss::weight`), its eigenvalues held above 1e-4 of the largest
  // (below, steps along the directions the points hardly fix ran off: more evaluations in all);
  // empty for the forward direction (BFGS's own start then).
  Eigen::MatrixXd gauss_newton_inverse(const Eigen::VectorXd& x);
  // The fitted template of this stage, back in the region's local frame.
  std::unique_ptr<FeatureTemplate> result(const Eigen::VectorXd& x) const;

 private:
  // Mean robust loss of the points' first-order distances to T^I.
  double reverse_term(Eigen::VectorXd& g);
  // The paper's M(T^I, R), distances capped at a tenth of the patch.
  double forward_inner_term(Eigen::VectorXd& g);
  // Closest data point of a template point given in the start frame.
  Closest closest_data(const Vec3& p) const;

  const Region& region_;
  const FitOptions o_; // (a copy: the objective outlives the options it was made with, stage_objective)
  StageSetup setup_;
  Mat3 R0_;
  Vec3 o0_;
  std::unique_ptr<FeatureTemplate> tmpl_;
  ParameterMap map_;
  std::vector<Vec3> points_;
  PartLayout inner_; // T^I's layout (the forward direction)
  std::vector<double> weights_inner_;
  std::unique_ptr<ObjectiveTerm> term_;
  std::vector<Vec3> sample_points_;  // a part's samples at the current parameters (reused)
  Eigen::MatrixXd sample_jacobians_; // and their 3 x P Jacobians, stacked
  // the reverse term's distances, their Jacobian and the loss's derivatives, kept between
  // evaluations (a Jacobian of 10,000 points is 0.8 MB: allocated afresh, its pages were faulted
  // in at every evaluation)
  Eigen::VectorXd distances_, weights_;
  Eigen::MatrixXd jacobian_;
};

// A fixed subsample of at most `count` points: every k-th point of the region. Isolated points
// stay in; the robust loss bounds their pull.
std::vector<Vec3> subsample(const Region& region, std::size_t count);

// ---- the decision's measure and the fit's uncertainty (evidence.cpp) ----

// The points every hypothesis is scored on: the region's points that are not isolated, every
// k-th of them where there are more than `count`.
std::vector<Vec3> score_points(const Region& region, std::size_t count);

// A base alone fitted to the points (local units): its pose, its surface, its score.
struct BaseFit {
  Pose pose;
  Base base;
  Score score;
};
// The flat base alone: the plane that maximizes the contaminated likelihood (reweighted from the
// region's robust base plane), scored.
BaseFit plane_fit(const Region& region, const std::vector<Vec3>& points);
// The quadric height field over the plane's fit that every curved base starts from (least squares
// reweighted by the residuals' EM weights; not valid for fewer than 20 points or a singular fit).
struct QuadricField {
  Pose plane; // the plane it stands on
  Eigen::Matrix<double, 6, 1> coefficients =
      Eigen::Matrix<double, 6, 1>::Zero(); // z = a0 + a1 x + a2 y + a3 x^2 + a4 x y + a5 y^2 there
  double noise = 0;                        // the last round's EM noise
  bool valid = false;
};
QuadricField quadric_field(const Region& region, const std::vector<Vec3>& points, const BaseFit& plane);
// A curved base of a type, from the quadric field of the same points (its score's BIC infinite
// where it fails or its radius of curvature is below the patch's size).
BaseFit curved_fit(const Region& region, const std::vector<Vec3>& points, BaseType type, const QuadricField& field);
// The free entries a curved base adds to the plane's three (1, 2 or 3; 0 for a plane).
int base_parameters(BaseType type);

// A fitted template (local units) scored on the points, with its void's evidence if it claims one.
Score template_score(const Region& region, const FeatureTemplate& local, const std::vector<Vec3>& points,
                     const std::optional<VoidEvidence>& void_evidence);

// The sandwich standard errors of a fitted template (local units) in world units.
StandardErrors standard_errors(const Region& region, const FeatureTemplate& local, const FitOptions& options,
                               const std::optional<VoidEvidence>& void_evidence);

// |q_k| over the bound of its map (0 for a parameter without one), and the share from which a
// parameter is at its bound.
double bound_share(const FeatureTemplate& t, int k);
constexpr double at_bound_share = 0.95;
// The largest share of stray points (the contaminated Gaussian's e) a feature found in a point
// set may leave (fit.cpp); in a mesh's region, beyond it, the warning `other_surfaces`.
constexpr double max_stray_share = 0.25;

// What to read before believing a fit's numbers (the template in local units).
std::vector<FitWarning> fit_warnings(const Region& region, const FeatureTemplate& local, const FitResult& result);

// The fit of one type with the base's score given (recognition scores the base once), from the
// type's automatic start or from `start` (local units): `judged(fit_unjudged(...), base)`.
FitResult fit_scored(const Region& region, TemplateType type, const FitOptions& options, const Score& base,
                     const std::vector<Vec3>& points, const FeatureTemplate* start = nullptr);
// A fit before its verdict, which alone needs the base's score: its result without `found`,
// `warnings`, `base_score` and `stop_bound` (with `failure` only where the fit itself failed: it
// left the finite numbers, or shrank to nothing); the fitted template in local units.
struct Unjudged {
  FitResult result;
  std::unique_ptr<FeatureTemplate> local;
};
Unjudged fit_unjudged(const Region& region, TemplateType type, const FitOptions& options,
                      const std::vector<Vec3>& points, const FeatureTemplate* start = nullptr);
// The fit with its verdict against the base's score (`fit_scored`'s second half).
FitResult judged(const Region& region, Unjudged fit, const Score& base);

// The region's points' distances to a fitted template (local units) into `result`'s sigma,
// mdhd_reverse and robust_cap: to its dense T^I's mesh `dense_inner` (exact), or without one to
// first order to its own surface (continued beyond its patch as its base).
void point_measures(const Region& region, const FeatureTemplate& local, const Geometry* dense_inner,
                    const FitOptions& options, FitResult& result);
// A fit whose measures are first-order (`stopped_early`) measured exactly: a recognition's winner.
void measure_exactly(const Region& region, FitResult& result, const FitOptions& options);

// The hypotheses without a feature: the plane, the best curved base (if one was fitted), and
// the better of them (the null every type is judged against).
struct Nulls {
  BaseFit plane;
  std::optional<BaseFit> curved;
  BaseFit best;
};
Nulls null_hypotheses(const Region& region, const std::vector<Vec3>& points, const FitOptions& options);

// A fit on a quadric tried again as the quadric's cylinder and sphere (from where it ended): the
// better by the criterion. (Only the winner's: the type's choice does not need it.)
FitResult specialized(const Region& region, FitResult fit, const FitOptions& options, const Nulls& nulls,
                      const std::vector<Vec3>& points);

// The hypotheses without a feature into `nulls` (their time into `nulls_s`, if given), and the
// types fitted on the plane (side by side with the nulls: only their verdicts need them), and on
// the curved base where `nulls.best` is curved and the points off the plane fits' winner are
// curved too (or the options give a curved base): for each, the better fit by the criterion. In
// the order of `types`.
std::vector<FitResult> fit_types(const Region& region, const std::vector<TemplateType>& types,
                                 const FitOptions& options, const std::vector<Vec3>& points, Nulls& nulls,
                                 double* nulls_s = nullptr);

// Distances beyond this count as this in sigma (isolated points are left out of sigma).
double sigma_cap(const Region& region);

// Robust sigma of the region's points (isolated ones left out) against its base plane, world units.
double base_plane_sigma(const Region& region);

} // namespace ffit::staged
