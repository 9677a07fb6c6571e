// The staged fit of one template type to a region (Algorithm 1's inner loop): the automatic
// start, three BFGS stages, the type's refinement and canonical form, the exact measures and the
// type's verdict. What is particular to a type comes from its kind (ffit/templates/kind.h).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "staged.h"

namespace ffit {

using namespace staged;
using Clock = std::chrono::steady_clock;

// The largest share of stray points (the contaminated Gaussian's e) a found feature may leave.
constexpr double max_stray_share = 0.25;

std::unique_ptr<FeatureTemplate> start_template(const Region& region, TemplateType type) {
  const TemplateKind& kind = template_kind(type);
  std::unique_ptr<FeatureTemplate> t = kind.start(region);
  // Where the region gives the start nothing to go on (no point above the noise), a start in
  // the middle of the patch, a sixth of it wide, three noise levels high: the fit decides.
  Eigen::VectorXd q = t->parameters();
  if (!q.allFinite()) {
    const double width = patch_size(region.patch) / 6;
    q.head<3>() = region.patch.center;
    q.segment<3>(3) = region.base.rotation;
    const std::vector<ParameterSpec>& specs = kind.intrinsics();
    for (std::size_t i = 0; i < specs.size(); ++i) {
      double& x = q[6 + static_cast<Eigen::Index>(i)];
      switch (specs[i].role) {
      case ParameterRole::extent: x = width; break;
      case ParameterRole::height: x = 3 * region.noise; break;
      case ParameterRole::depth: x = std::isfinite(x) ? x : 0.0; break;
      }
    }
    t->set_parameters(q);
  }
  return t;
}

FitResult fit_template(const Region& region, TemplateType type, const FitOptions& options) {
  const std::vector<Vec3> points = score_points(region, options.score_points);
  return fit_scored(region, type, options, base_score(region, points), points);
}

namespace staged {

FitResult fit_scored(const Region& region, TemplateType type, const FitOptions& options, const Score& base,
                     const std::vector<Vec3>& points) {
  const auto t0 = Clock::now();
  FitResult result;
  result.type = type;
  result.direction = options.direction;
  std::unique_ptr<FeatureTemplate> current = start_template(region, type);
  const std::unique_ptr<FeatureTemplate> start_local = current->clone();
  result.start = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  Eigen::MatrixXd H;
  for (int stage = 0; stage < stage_count; ++stage) {
    const auto ts = Clock::now();
    StageObjective objective(region, *current, options, stage);
    BfgsOptions bo;
    bo.max_iterations = options.max_iterations;
    bo.gradient_tolerance = 1e-7;
    bo.f_tolerance = 1e-10;
    bo.inverse_hessian = H;
    const BfgsResult r = bfgs_minimize([&](const Eigen::VectorXd& x, Eigen::VectorXd& g) { return objective(x, g); },
                                       objective.x0(), bo);
    H = r.inverse_hessian;
    std::unique_ptr<FeatureTemplate> next = objective.result(r.x);
    if (!next->parameters().allFinite()) { // kept from the stage before: the objective went off
      result.failure = "the " + current->name() + " fit left the finite numbers";
      result.status = BfgsStatus::non_finite;
      break;
    }
    current = std::move(next);
    StageReport report;
    report.name = stage == 0 ? "coarse" : stage == 1 ? "fine" : "final";
    report.density = objective.setup().density;
    report.points = std::min(objective.setup().points, region.points.size());
    report.robust_scale = objective.setup().scale * region.scale;
    report.lambda = objective.setup().lambda;
    report.objective = r.f;
    report.iterations = r.iterations;
    report.evaluations = r.evaluations;
    report.status = r.status;
    report.time_s = seconds_since(ts);
    result.stages.push_back(report);
    result.iterations += r.iterations;
    result.evaluations += r.evaluations;
    result.objective = r.f;
    result.status = r.status;
  }
  // A stall of the line search at the optimum of a rough objective is a converged fit; only the
  // iteration limit or a non-finite objective is a failure.
  result.converged = result.status == BfgsStatus::converged || result.status == BfgsStatus::line_search_stall;
  const TemplateKind& kind = current->kind();
  if (const std::optional<Refinement> refined = kind.refine(region, *current, options.direction)) {
    StageReport report;
    report.name = refined->name;
    report.points = refined->points;
    report.robust_scale = refined->robust_scale * region.scale;
    report.objective = refined->objective;
    report.iterations = refined->iterations;
    report.evaluations = refined->evaluations;
    report.status = refined->status;
    report.time_s = refined->time_s;
    result.stages.push_back(report);
    result.iterations += report.iterations;
    result.evaluations += report.evaluations;
  }
  kind.canonicalize(*current, !region.normals.empty());

  // Exact measures against the dense T^I (local units, reported in world units), from the
  // samples and faces of the layout (the digitized mesh's soup, without building the mesh).
  Layout dense = current->layout(options.sigma_density);
  Geometry dense_inner = part_geometry(*current, dense.inner);
  if (!has_area(dense_inner)) { // (types.h)
    // the template shrank to nothing (a radius at 0): there is no such feature to measure; the
    // numbers are the start's
    result.failure = "the " + current->name() + " shrank to a surface without area";
    current = start_local->clone();
    dense = current->layout(options.sigma_density);
    dense_inner = part_geometry(*current, dense.inner);
  }
  const std::unique_ptr<DistanceField> to_template = mesh_distance(dense_inner, options.engine);
  const double cap = sigma_cap(region);
  std::vector<double> to_dense(region.points.size());
  parallel_for(region.points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) to_dense[i] = to_template->distance(region.points[i]);
  });
  std::vector<double> capped;
  double reverse_sum = 0;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i]) continue; // an isolated point's distance says nothing of the fit
    reverse_sum += to_dense[i];
    capped.push_back(std::min(to_dense[i], cap));
  }
  result.sigma = (capped.size() >= 2 ? sigma(capped) : 0.0) * region.scale;
  result.robust_cap = cap * region.scale;
  result.mdhd_reverse = reverse_sum / static_cast<double>(std::max<std::size_t>(capped.size(), 1)) * region.scale;
  result.mdhd = mdhd(dense_inner, *region.tree) * region.scale;
  if (!dense.outer.samples.empty()) result.void_distance = mdhd(part_geometry(*current, dense.outer), *region.inlier_tree) * region.scale;
  result.fitted = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  // The decision's measure on the same points as the base's, the uncertainty, the support
  const std::optional<VoidEvidence> void_evidence = kind.void_evidence(region, *current);
  result.score = template_score(region, *current, points, void_evidence);
  result.base_score = base;
  result.standard_errors = standard_errors(region, *current, options, void_evidence);
  for (std::size_t i = 0; i < region.points.size(); ++i) result.support += !region.outlier[i] && kind.supports(*current, region.points[i]);
  // Whether the feature is there (Algorithm 1's flat null hypothesis), as its kind decides
  result.plane_sigma = base_plane_sigma(region);
  if (!result.failure.empty()) {
    result.found = false;
  } else {
    Evidence evidence;
    evidence.bic = result.score.bic;
    evidence.base_bic = base.bic;
    evidence.sigma = result.sigma;
    evidence.plane_sigma = result.plane_sigma;
    const Verdict verdict = kind.judge(region, *result.fitted, evidence);
    result.found = verdict.found;
    result.failure = verdict.failure;
    // a scan of a surface has most of its points on it: a template that leaves more than a
    // quarter of them as strays is no surface of the region's (a curved sheet through a cloud of
    // uniform noise beats a plane by BIC, with 43% of the points off both)
    if (result.found && result.score.contamination > max_stray_share) {
      char text[160];
      std::snprintf(text, sizeof text, "%.0f%% of the region's points lie off it (more than a quarter): the region is not a surface it explains",
                    100 * result.score.contamination);
      result.found = false;
      result.failure = text;
    }
    // a feature is a measurement: one whose size the data does not bound is not there, unless
    // the size ran to the end of its map (the region holds only part of it: found, with the
    // warning)
    const std::vector<ParameterSpec>& specs = kind.intrinsics();
    for (std::size_t i = 0; i < specs.size() && result.found; ++i)
      if (!std::isfinite(result.standard_errors.intrinsic[static_cast<Eigen::Index>(i)]) &&
          !(bound_share(*current, 6 + static_cast<int>(i)) >= at_bound_share)) {
        result.found = false;
        result.failure = "the data does not bound its " + specs[i].name + " (its standard error is unbounded): no " + kind.name() +
                         " is measured here";
      }
  }
  result.warnings = fit_warnings(region, *current, result);
  result.time_s = seconds_since(t0);
  return result;
}

} // namespace staged

} // namespace ffit
