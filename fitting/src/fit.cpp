// The staged fit of one template type to a region (Algorithm 1's inner loop): the automatic
// start, three BFGS stages, the type's refinement and canonical form, the exact measures and the
// type's verdict. What is particular to a type comes from its kind (ffit/templates/kind.h).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "staged.h"

namespace ffit {

using namespace staged;
using Clock = std::chrono::steady_clock;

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
        case ParameterRole::extent:
          x = width;
          break;
        case ParameterRole::height:
          x = 3 * region.noise;
          break;
        case ParameterRole::depth:
          x = std::isfinite(x) ? x : 0.0;
          break;
      }
    }
    t->set_parameters(q);
  }
  return t;
}

void validate(const FitOptions& o) {
  const auto range = [](const char* name, long long value, long long lo, long long hi) {
    if (value < lo || value > hi)
      throw InvalidArgument(std::string("FitOptions::") + name + " " + std::to_string(value) +
                            ": expected a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
  };
  range("coarse_density", o.coarse_density, 2, 400);
  range("fine_density", o.fine_density, 2, 400);
  range("sigma_density", o.sigma_density, 2, 400);
  range("max_iterations", o.max_iterations, 1, 100000);
  range("control.threads", o.control.threads, 0, 65536);
  const std::pair<const char*, std::size_t> counts[] = {{"coarse_points", o.coarse_points},
                                                        {"fine_points", o.fine_points},
                                                        {"fine_stage_points", o.fine_stage_points},
                                                        {"score_points", o.score_points}};
  for (const auto& [name, n] : counts)
    if (n < 1) throw InvalidArgument(std::string("FitOptions::") + name + " 0: expected at least 1 point");
  if (!(o.truncation > 0) || !std::isfinite(o.truncation))
    throw InvalidArgument("FitOptions::truncation " + message_number(o.truncation) +
                          ": expected a finite positive number of noise levels");
  for (double l : o.lambda)
    if (!(l >= 0) || !std::isfinite(l))
      throw InvalidArgument("FitOptions::lambda " + message_number(l) + ": expected finite weights of 0 or more");
}

FitResult fit_template(const Region& region, TemplateType type, const FitOptions& given) {
  validate(given);
  FitOptions options = given;
  options.stop_hopeless = false; // (the fit asked for is measured, whatever its chances)
  FitResult out;
  run_controlled(options.control, [&] {
    const std::vector<Vec3> points = score_points(region, options.score_points);
    Nulls nulls;
    FitResult fit = std::move(fit_types(region, {type}, options, points, nulls)[0]);
    out = specialized(region, std::move(fit), options, nulls, points);
  });
  return out;
}

namespace staged {

Nulls null_hypotheses(const Region& region, const std::vector<Vec3>& points, const FitOptions& options) {
  Nulls out;
  out.plane = plane_fit(region, points);
  out.best = out.plane;
  const BaseType only = options.base.value_or(BaseType::plane);
  if (options.base && only == BaseType::plane) return out;
  // the quadric first: a cylinder's or sphere's likelihood is at most the quadric's (they are
  // special cases of it), so their BIC is at least the quadric's less ln n for each parameter
  // fewer (one, two); where that does not beat the plane they are not fitted
  const double log_n = std::log(static_cast<double>(std::max<std::size_t>(points.size(), 1)));
  double quadric_bic = -std::numeric_limits<double>::infinity();
  const QuadricField field = quadric_field(region, points, out.plane); // (every curved base's start)
  for (BaseType type : {BaseType::quadric, BaseType::cylinder, BaseType::sphere}) {
    if (options.base && type != only) continue;
    const int fewer = base_parameters(BaseType::quadric) - base_parameters(type);
    if (!options.base && type != BaseType::quadric && !(quadric_bic - fewer * log_n < out.plane.score.bic)) continue;
    BaseFit fit = curved_fit(region, points, type, field);
    if (type == BaseType::quadric && std::isfinite(fit.score.bic))
      quadric_bic = fit.score.bic; // (else the others are tried)
    if (!std::isfinite(fit.score.bic)) continue;
    if (!out.curved || fit.score.bic < out.curved->score.bic) out.curved = fit;
  }
  // a base given is the hypothesis; else the better one
  if (out.curved && (options.base || out.curved->score.bic < out.plane.score.bic)) out.best = *out.curved;
  return out;
}

namespace {

// The region with its points moved along the base's normal onto its tangent plane at the middle
// (x, y, z - z_B(x, y) in the base's frame): a feature on a curved base stands there on a plane,
// where the types' starts look for it.
Region flattened(const Region& region, const BaseFit& base) {
  Region flat = region;
  for (std::size_t i = 0; i < flat.points.size(); ++i) {
    const Vec3 l = base.pose.to_local(region.points[i]);
    flat.points[i] = base.pose.to_world(Vec3(l.x(), l.y(), above_base(base.base, l)));
  }
  flat.base = base.pose;
  std::vector<Point> all, inliers;
  for (std::size_t i = 0; i < flat.points.size(); ++i) {
    all.push_back(to_point(flat.points[i]));
    if (!flat.outlier[i]) inliers.push_back(all.back());
  }
  flat.tree = std::make_shared<PointSetDistance>(std::move(all));
  flat.inlier_tree =
      inliers.size() == flat.points.size() ? flat.tree : std::make_shared<PointSetDistance>(std::move(inliers));
  return flat;
}

// A type's start on a curved base: its start in the region flattened onto the base (`flattened`),
// lifted back onto the base (its center raised by the base's height there, its normal the base's,
// its axis in the base's tangent plane), with the base's curvatures and principal direction in its
// frame.
std::unique_ptr<FeatureTemplate> curved_start(const Region& flat_region, TemplateType type, const BaseFit& base) {
  std::unique_ptr<FeatureTemplate> t = start_template(flat_region, type);
  const Pose at = t->pose();
  const Vec3 l = base.pose.to_local(at.center);
  double fx = 0, fy = 0;
  const double z = base_height(base.base, l.x(), l.y(), &fx, &fy);
  const Mat3 R = base.pose.matrix();
  Vec3 normal = R * Vec3(-fx, -fy, 1).normalized();
  const bool flipped = at.normal().dot(base.pose.normal()) < 0;
  if (flipped) normal = -normal;
  Vec3 axis = at.axis() - at.axis().dot(normal) * normal;
  if (axis.norm() < 1e-9) axis = any_perpendicular(normal);
  const Pose pose = Pose::from_axes(base.pose.to_world(Vec3(l.x(), l.y(), l.z() + z)), normal, axis);
  Eigen::VectorXd q = t->parameters();
  q.head<3>() = pose.center, q.segment<3>(3) = pose.rotation;
  Base b = base.base;
  if (flipped) b.k1 = -b.k1, b.k2 = -b.k2;
  Vec3 d = R * Vec3(std::cos(base.base.angle), std::sin(base.base.angle), 0);
  d -= d.dot(normal) * normal;
  b.angle = b.type == BaseType::sphere ? 0.0 : std::atan2(d.dot(pose.v()), d.dot(pose.axis()));
  t->base = b;
  Eigen::VectorXd with_base(q.size() + 3);
  with_base << q, b.k1, b.k2, b.angle;
  t->set_parameters(with_base);
  return t;
}

// Whether a fit's base is one the data measures: a plane, or a curved base with a curvature
// beyond two standard errors from 0. (Where the feature covers the patch, a ridge as wide as its
// map allows, the feature's bend and the base's trade off, and a barely curved base under a wide
// ridge took a low step for a ridge on a patch of 4.8 at noise 0.1%.)
bool base_measured(const FitResult& r) {
  const Base& b = r.fitted->base;
  if (b.type == BaseType::plane) return true;
  const Eigen::VectorXd& se = r.standard_errors.intrinsic;
  const Eigen::Index at = se.size() - 3;
  const bool first = std::abs(b.k1) > 2 * se[at],
             second = b.type == BaseType::quadric && std::abs(b.k2) > 2 * se[at + 1];
  return first || second;
}

// `into`'s time and phases with `other`'s added (two fits of a type, one kept).
void add_time(FitResult& into, const FitResult& other) {
  into.time_s += other.time_s;
  FitPhases& a = into.phases;
  const FitPhases& b = other.phases;
  a.start += b.start, a.stages += b.stages, a.refine += b.refine, a.measures += b.measures, a.score += b.score,
      a.errors += b.errors;
}

// The better of two fits of one type: one that is there over one that is not, one on a base the
// data measures over one on a base it does not, then the smaller BIC.
bool better(const FitResult& a, const FitResult& b) {
  if (a.found != b.found) return a.found;
  if (base_measured(a) != base_measured(b)) return base_measured(a);
  return a.score.bic < b.score.bic;
}

// Whether the base is curved where the feature is not: the points off the plane fits' winner (its
// kind's `supports`), moved onto its base (`onto_base`), fitted alone as a plane and as the curved
// base's type. The base alone takes
// a feature on a flat base for a curved base where the feature bends it (the flanks of a bump
// three noise levels high bent a quadric past the plane); off the feature it is flat. Without a
// winner, or with too few points off it, the curved fits are tried.
bool curved_off_feature(const Region& region, const std::vector<Vec3>& points, const FitResult* winner,
                        const Nulls& nulls) {
  if (!winner) return true;
  const std::unique_ptr<FeatureTemplate> local = to_frame(*winner->fitted, region.offset, region.scale);
  const TemplateKind& kind = local->kind();
  std::vector<Vec3> off; // (moved onto the base the feature stands on: a step's two levels are one base)
  for (const Vec3& p : points)
    if (!kind.supports(*local, p)) off.push_back(kind.onto_base(*local, p));
  if (off.size() < 200) return true;
  const BaseFit plane = plane_fit(region, off);
  return curved_fit(region, off, nulls.curved->base.type, quadric_field(region, off, plane)).score.bic <
         plane.score.bic;
}

// The order in which threads take the fits (parallel_each): the longest first, as their kinds'
// `fit_cost` rates them (in their order among equals), the bases alone (`nulls`) as the index
// `types.size()`, rated 2: longer than most types' fits, and mostly on one thread.
std::vector<std::size_t> longest_first(const std::vector<TemplateType>& types, bool nulls) {
  std::vector<std::size_t> order(types.size() + (nulls ? 1 : 0));
  std::iota(order.begin(), order.end(), std::size_t{0});
  const auto cost = [&](std::size_t k) { return k < types.size() ? template_kind(types[k]).fit_cost() : 2.0; };
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return cost(a) > cost(b); });
  return order;
}

} // namespace

std::vector<FitResult> fit_types(const Region& region, const std::vector<TemplateType>& types,
                                 const FitOptions& options, const std::vector<Vec3>& points, Nulls& nulls,
                                 double* nulls_s) {
  const bool on_plane = !options.base || *options.base == BaseType::plane;
  const auto fit_nulls = [&] {
    const auto t0 = Clock::now();
    nulls = null_hypotheses(region, points, options);
    if (nulls_s) *nulls_s = seconds_since(t0);
  };
  // the types' fits are independent: side by side (each in its own slot, in order); on the plane
  // the bases alone are one more of them (only the fits' verdicts read the bases' score)
  std::vector<FitResult> plane(types.size());
  if (on_plane) {
    std::vector<Unjudged> pending(types.size());
    // (the longest first: on TBB's fixed split of the five ranges one thread could be left with
    // the longest two; benchmarks/REPORT.md measures the recognitions)
    const std::vector<std::size_t> order = longest_first(types, true);
    std::atomic<std::size_t> done{0};
    parallel_each(order, [&](std::size_t i) {
      if (i == types.size())
        fit_nulls();
      else
        pending[i] = fit_unjudged(region, types[i], options, points);
      report_progress(0.7 * static_cast<double>(++done) /
                      static_cast<double>(order.size())); // (the fits on a curved base after)
    });
    for (std::size_t i = 0; i < types.size(); ++i) plane[i] = judged(region, std::move(pending[i]), nulls.best.score);
  } else {
    fit_nulls();
  }
  // the curved fits where a curved base is given, or where the best base alone is curved, also
  // off the plane fits' winner
  bool on_curve = nulls.curved && (options.base || nulls.best.base.type != BaseType::plane);
  if (!on_plane && !on_curve) {
    std::atomic<std::size_t> done{0};
    parallel_each(longest_first(types, false), [&](std::size_t i) {
      plane[i] = fit_scored(region, types[i], options, nulls.best.score, points);
      report_progress(0.7 + 0.25 * static_cast<double>(++done) / static_cast<double>(types.size()));
    });
  }
  if (on_curve && on_plane) {
    const FitResult* winner = nullptr;
    for (const FitResult& f : plane)
      if (f.found && (!winner || f.score.bic < winner->score.bic)) winner = &f;
    on_curve = curved_off_feature(region, points, winner, nulls);
  }
  // a curved base given that the region's base alone could not be fitted as: said, on the plane
  if (options.base && *options.base != BaseType::plane && !nulls.curved)
    for (FitResult& f : plane)
      f.warnings.push_back(
          {"base_not_fitted", "the region's base alone could not be fitted as a " + to_string(*options.base) +
                                  " (its radius of curvature below the patch's side, or no fit): the " +
                                  to_string(f.type) + " was fitted on a plane"});
  if (!on_curve) return plane;
  std::vector<FitResult> out(types.size());
  const Region flat = flattened(region, *nulls.curved); // (once for all the types' starts)
  std::atomic<std::size_t> done{0};
  parallel_each(longest_first(types, false), [&](std::size_t i) {
    FitResult curved = fit_scored(region, types[i], options, nulls.best.score, points,
                                  curved_start(flat, types[i], *nulls.curved).get());
    if (!on_plane || better(curved, plane[i])) { // (a curved base given: the curved fit alone)
      add_time(curved, plane[i]);
      out[i] = std::move(curved);
    } else {
      add_time(plane[i], curved);
      out[i] = std::move(plane[i]);
    }
    report_progress(0.7 + 0.25 * static_cast<double>(++done) / static_cast<double>(types.size()));
  });
  return out;
}

FitResult specialized(const Region& region, FitResult fit, const FitOptions& options, const Nulls& nulls,
                      const std::vector<Vec3>& points) {
  // a quadric that wins is tried as its special cases, a cylinder (its larger curvature) and a
  // sphere (their mean), from where it ended: fewer parameters, chosen by the same criterion
  // (the base alone chose the quadric with the feature in it, which a quadric bends to best)
  if (options.base || fit.fitted->base.type != BaseType::quadric) return fit;
  const std::unique_ptr<FeatureTemplate> local = to_frame(*fit.fitted, region.offset, region.scale);
  for (BaseType special : {BaseType::cylinder, BaseType::sphere}) {
    std::unique_ptr<FeatureTemplate> start = local->clone();
    Eigen::VectorXd q = start->parameters();
    const Eigen::Index b = q.size() - 3;
    const double k1 = q[b], k2 = q[b + 1];
    if (special == BaseType::cylinder) {
      const bool second = std::abs(k2) > std::abs(k1);
      q[b] = second ? k2 : k1, q[b + 1] = 0, q[b + 2] += second ? M_PI / 2 : 0.0;
    } else {
      q[b] = q[b + 1] = (k1 + k2) / 2, q[b + 2] = 0;
    }
    start->base.type = special;
    start->set_parameters(q);
    FitResult other = fit_scored(region, fit.type, options, nulls.best.score, points, start.get());
    if (better(other, fit)) std::swap(fit, other);
    add_time(fit, other);
  }
  return fit;
}

void point_measures(const Region& region, const FeatureTemplate& local, const Geometry* dense_inner,
                    const FitOptions& options, FitResult& result) {
  const double cap = sigma_cap(region);
  std::vector<double> to(region.points.size());
  if (!dense_inner) {
    Eigen::VectorXd d;
    local.surface_distances(region.points, d, nullptr);
    for (std::size_t i = 0; i < to.size(); ++i) to[i] = std::abs(d[static_cast<Eigen::Index>(i)]);
  } else {
    const std::unique_ptr<DistanceField> to_template = mesh_distance(*dense_inner, options.engine);
    parallel_for(region.points.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t k = begin; k < end; ++k) to[k] = to_template->distance(region.points[k]);
    });
  }
  std::vector<double> capped;
  double reverse_sum = 0;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i]) continue; // an isolated point's distance says nothing of the fit
    reverse_sum += to[i];
    capped.push_back(std::min(to[i], cap));
  }
  result.sigma = (capped.size() >= 2 ? sigma(capped) : 0.0) * region.scale;
  result.robust_cap = cap * region.scale;
  result.mdhd_reverse = reverse_sum / static_cast<double>(std::max<std::size_t>(capped.size(), 1)) * region.scale;
}

void measure_exactly(const Region& region, FitResult& result, const FitOptions& options) {
  if (!result.stopped_early) return;
  const auto t0 = Clock::now();
  const std::unique_ptr<FeatureTemplate> local = to_frame(*result.fitted, region.offset, region.scale);
  const Layout dense = local->layout(options.sigma_density);
  const Geometry dense_inner = part_geometry(*local, dense.inner);
  const Geometry dense_outer = part_geometry(*local, dense.outer);
  // (a template without area has no mesh to measure against: its first-order measures stand, and
  // it is no hopeless fit)
  if (!has_area(dense_inner)) {
    result.stopped_early = false, result.stop_bound = 0;
    return;
  }
  // (the points' distances to the dense T^I, whose tree is built first, beside the template's
  // distances to the points, which need no tree of their own)
  parallel_invoke([&] { point_measures(region, *local, &dense_inner, options, result); },
                  [&] {
                    result.mdhd = mdhd(dense_inner, *region.tree) * region.scale;
                    if (has_area(dense_outer))
                      result.void_distance = mdhd(dense_outer, *region.inlier_tree) * region.scale;
                  });
  result.stopped_early = false, result.stop_bound = 0;
  const double spent = seconds_since(t0);
  result.phases.measures += spent, result.time_s += spent;
}

Unjudged fit_unjudged(const Region& region, TemplateType type, const FitOptions& options,
                      const std::vector<Vec3>& points, const FeatureTemplate* start) {
  const auto t0 = Clock::now();
  Unjudged out;
  FitResult& result = out.result;
  result.type = type;
  result.direction = options.direction;
  std::unique_ptr<FeatureTemplate> current = start ? start->clone() : start_template(region, type);
  const std::unique_ptr<FeatureTemplate> start_local = current->clone();
  result.start = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  result.phases.start = seconds_since(t0);
  Eigen::MatrixXd H;
  for (int stage = 0; stage < stage_count; ++stage) {
    const auto ts = Clock::now();
    StageObjective objective(region, *current, options, stage);
    BfgsOptions bo;
    bo.max_iterations = options.max_iterations;
    bo.gradient_tolerance = 1e-7;
    bo.f_tolerance = 1e-10;
    bo.inverse_hessian = H;
    if (options.gauss_newton_start) {
      Eigen::MatrixXd gn = objective.gauss_newton_inverse(objective.x0());
      if (gn.size() > 0 && gn.allFinite()) bo.inverse_hessian = std::move(gn);
    }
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
    result.phases.stages += report.time_s;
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
    result.phases.refine = report.time_s;
    result.stages.push_back(report);
    result.iterations += report.iterations;
    result.evaluations += report.evaluations;
  }
  const Pose before = current->pose();
  kind.canonicalize(*current, !region.normals.empty());
  carry_base(*current, before);

  // The dense T^I (local units), from the samples and faces of its layout (the digitized mesh's
  // soup, without building the mesh)
  const auto tm = Clock::now();
  // (a fit that cannot win is measured on a coarser mesh: `stopped_early`)
  const int density =
      options.stop_hopeless ? std::min(options.sigma_density, options.fine_density) : options.sigma_density;
  Layout dense = current->layout(density);
  Geometry dense_inner = part_geometry(*current, dense.inner);
  // (a hole's T^O too: the paper's forward objective can close a hole's disk into a slit, its
  // void's deepest line, where M(T^O, R) is no smaller than over the disk)
  const auto without_area = [](const Geometry& inner, const Layout& layout, const FeatureTemplate& t) {
    return !has_area(inner) || (!layout.outer.samples.empty() && !has_area(part_geometry(t, layout.outer)));
  };
  if (without_area(dense_inner, dense, *current)) { // (types.h)
    // the template shrank to nothing (a radius at 0): there is no such feature to measure; the
    // numbers are the start's
    result.failure = "the " + current->name() + " shrank to a surface without area";
    current = start_local->clone();
    dense = current->layout(density);
    dense_inner = part_geometry(*current, dense.inner);
  }
  result.phases.measures = seconds_since(tm);
  // The decision's measure on the same points as the base's, the uncertainty, the support
  const auto tv = Clock::now();
  const std::optional<VoidEvidence> void_evidence = kind.void_evidence(region, *current);
  result.score = template_score(region, *current, points, void_evidence);
  result.phases.score = seconds_since(tv);
  // The points' distances: exactly, to the dense T^I's mesh; or, where only the winner of a
  // recognition will be measured so (FitOptions::stop_hopeless), to first order to its own
  // surface for now (`recognize` measures its winner exactly, `measure_exactly`)
  const auto tx = Clock::now();
  result.stopped_early = options.stop_hopeless;
  // (a start without area too, after the fall-back: its first-order distances, no mesh measures)
  const bool inner_area = has_area(dense_inner);
  point_measures(region, *current, result.stopped_early || !inner_area ? nullptr : &dense_inner, options, result);
  if (inner_area) result.mdhd = mdhd(dense_inner, *region.tree) * region.scale;
  if (!dense.outer.samples.empty()) {
    const Geometry outer = part_geometry(*current, dense.outer);
    if (has_area(outer)) result.void_distance = mdhd(outer, *region.inlier_tree) * region.scale;
  }
  result.fitted = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  result.phases.measures += seconds_since(tx);
  const auto te = Clock::now();
  result.standard_errors = standard_errors(region, *current, options, void_evidence);
  result.phases.errors = seconds_since(te);
  for (std::size_t i = 0; i < region.points.size(); ++i)
    result.support += !region.outlier[i] && kind.supports(*current, region.points[i]);
  result.plane_sigma = base_plane_sigma(region);
  result.time_s = seconds_since(t0);
  out.local = std::move(current);
  return out;
}

FitResult judged(const Region& region, Unjudged fit, const Score& base) {
  const auto t0 = Clock::now();
  FitResult& result = fit.result;
  const std::unique_ptr<FeatureTemplate>& current = fit.local;
  const TemplateKind& kind = current->kind();
  result.base_score = base;
  if (result.stopped_early) result.stop_bound = base.bic;
  // Whether the feature is there (Algorithm 1's flat null hypothesis), as its kind decides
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
    // uniform noise beats a plane by BIC, with 43% of the points off both). A mesh's region is
    // surface by construction: its points off the feature lie on the part's other faces, which a
    // region of a real part holds (a sphere about a bolt hole in a thick flange: the bore's far
    // wall, the flange's rim and chamfers, half the points), so there it is a warning
    // (`other_surfaces`, fit_warnings), not a refusal.
    if (result.found && result.score.contamination > max_stray_share && region.surface_faces == 0) {
      char text[160];
      std::snprintf(
          text, sizeof text,
          "%.0f%% of the region's points lie off it (more than a quarter): the region is not a surface it explains",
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
        result.failure = "the data does not bound its " + specs[i].name + " (its standard error is unbounded): no " +
                         kind.name() + " is measured here";
      }
  }
  result.warnings = fit_warnings(region, *current, result);
  result.time_s += seconds_since(t0);
  return std::move(result);
}

FitResult fit_scored(const Region& region, TemplateType type, const FitOptions& options, const Score& base,
                     const std::vector<Vec3>& points, const FeatureTemplate* start) {
  return judged(region, fit_unjudged(region, type, options, points, start), base);
}

} // namespace staged

} // namespace ffit
