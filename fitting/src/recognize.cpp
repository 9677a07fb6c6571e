// Recognition (Algorithm 1) with a stated model-selection rule: every type fitted, each scored
// with its base alone on the same points, and the hypothesis with the smallest BIC chosen.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "staged.h"

namespace ffit {

namespace {

Recognition recognized(const Region& region, const RecognizeOptions& options, bool second_look);

// The recognition's own thresholds (docs/how-it-works.md, "Recognition's thresholds"); the
// decision's margin is an option (`RecognizeOptions::ambiguity`).

// Points a free parameter a decision needs (the rule `low_support` states for one fit): BIC's
// penalty assumes far more points than parameters.
constexpr std::size_t kPointsPerParameter = 10;
// The noise levels off a winner's surface beyond which a point is not explained by it.
constexpr double kExplainedBand = 3;
// Clark and Evans' ratio below which points left unexplained are a cluster: 1 for strays spread
// at random, near 0 for a feature; 0.6 is well below what strays give, and well above a feature's.
constexpr double kClusteredRatio = 0.6;

// Too few points for any decision: fewer than ten a free parameter of the largest hypothesis
// (the rule `low_support` states for one fit; BIC's penalty assumes far more points than
// parameters: ten points of a uniform cloud gave a step 42.6 ahead of none).
std::optional<FitWarning> too_few_points(const Recognition& r, std::size_t scored) {
  int most = r.none.parameters;
  for (const FitResult& c : r.candidates) most = std::max(most, c.score.parameters);
  const std::size_t needed = kPointsPerParameter * static_cast<std::size_t>(std::max(most, 1));
  if (scored >= needed) return std::nullopt;
  return FitWarning{"too_few_points", "the region's " + std::to_string(scored) +
                                          " points are too few to tell its hypotheses apart (" +
                                          std::to_string(needed) + " or more for their up to " + std::to_string(most) +
                                          " free parameters): the choice is not one to trust"};
}

// The points a winner leaves unexplained are clustered: at least kPointsPerParameter a free
// parameter of it (and a hundredth of the points) lie beyond kExplainedBand of its noise levels of
// its surface, and their nearest neighbours in its base plane are closer than kClusteredRatio of
// what as many points spread over the patch would be (Clark and Evans' ratio).
bool leaves_a_cluster(const Region& region, const FitResult& winner, const std::vector<Vec3>& points) {
  const std::unique_ptr<FeatureTemplate> local = to_frame(*winner.fitted, region.offset, region.scale);
  Eigen::VectorXd d;
  local->surface_distances(points, d, nullptr);
  const double band = kExplainedBand * winner.score.noise / region.scale;
  const Pose& base = region.base;
  std::vector<Vec3> off;
  for (std::size_t i = 0; i < points.size(); ++i)
    if (std::abs(d[static_cast<Eigen::Index>(i)]) > band) {
      const Vec3 l = base.to_local(points[i]);
      off.emplace_back(l.x(), l.y(), 0);
    }
  const std::size_t needed = std::max<std::size_t>(
      kPointsPerParameter * static_cast<std::size_t>(std::max(winner.score.parameters, 1)), points.size() / 100);
  if (off.size() < needed) return false;
  const PointSetDistance tree(off);
  double sum = 0;
  for (const Vec3& p : off) {
    const std::vector<std::size_t> nn = tree.nearest(p, 2);
    sum += nn.size() > 1 ? (off[nn[1]] - p).norm() : 0;
  }
  const double area = region.patch.length_x * region.patch.length_y;
  const double spread = 0.5 * std::sqrt(area / static_cast<double>(off.size()));
  return sum / static_cast<double>(off.size()) < kClusteredRatio * spread;
}

// A second feature beside the winner: the points it explains on its feature moved onto its base,
// the region recognized again; a feature found there decisively (ahead of none and the runner-up
// by the ambiguity), whose center is off the winner's feature and the winner's off its, is one.
std::optional<FitWarning> several_features(const Region& region, const FitResult& winner,
                                           const RecognizeOptions& options) {
  const std::unique_ptr<FeatureTemplate> local = to_frame(*winner.fitted, region.offset, region.scale);
  const TemplateKind& kind = local->kind();
  Eigen::VectorXd d;
  local->surface_distances(region.points, d, nullptr);
  const double band = 3 * winner.score.noise / region.scale;
  const Pose pose = local->pose();
  Geometry flat;
  flat.points.reserve(region.points.size());
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    Vec3 p = region.points[i];
    if (std::abs(d[static_cast<Eigen::Index>(i)]) <= band) {
      const Vec3 q = kind.onto_base(*local, p);
      if (kind.supports(*local, p) || q != p) p = q - above_base(local->base, pose.to_local(q)) * pose.normal();
    }
    flat.points.push_back(to_point(region.to_world(p)));
  }
  Region again;
  try {
    again = prepare_region(flat, "the region without its feature", options.fit.engine);
  } catch (const InvalidInput&) {
    return std::nullopt;
  }
  const Recognition second = recognized(again, options, false);
  if (!second.type || second.ambiguous || !(second.margin.none >= options.ambiguity)) return std::nullopt;
  for (const FitResult& c : second.candidates) {
    if (c.type != *second.type) continue;
    const Vec3 there = c.fitted->pose().center, here = winner.fitted->pose().center;
    if (winner.fitted->kind().supports(*winner.fitted, there) || c.fitted->kind().supports(*c.fitted, here))
      return std::nullopt;
    char text[320];
    std::snprintf(text, sizeof text,
                  "the region holds more than one feature: beside this %s, a %s at (%.6g, %.6g, %.6g), %.4g from it, "
                  "%.1f ahead of none "
                  "without the first; the fit describes one of them (a region about each measures each)",
                  kind.name().c_str(), to_string(c.type).c_str(), there.x(), there.y(), there.z(),
                  (there - here).norm(), second.margin.none);
    return FitWarning{"several_features", text};
  }
  return std::nullopt;
}

// recognize's work, inside its controlled call; `second_look`: whether a winner that leaves a
// cluster of points unexplained is looked at again for a second feature.
Recognition recognized(const Region& region, const RecognizeOptions& options, bool second_look) {
  const auto t0 = std::chrono::steady_clock::now();
  Recognition out;
  out.plane_sigma = staged::base_plane_sigma(region);
  const std::vector<Vec3> points = staged::score_points(region, options.fit.score_points);
  const std::vector<TemplateType> types = options.types.empty() ? region_types() : options.types;
  staged::Nulls nulls;
  out.candidates = staged::fit_types(region, types, options.fit, points, nulls, &out.nulls_s);
  out.none = nulls.best.score;
  out.none_base = nulls.best.base;
  out.none_base.k1 /= region.scale, out.none_base.k2 /= region.scale;
  out.none_pose = Pose{region.to_world(nulls.best.pose.center), nulls.best.pose.rotation};
  // The smallest BIC among the features that are there and the flat base. The runner-up: the
  // next smallest among the other hypotheses, where a fit not found there counts unless it was
  // refused for another reason than the criterion (a BIC below the base's, yet not there).
  double best = out.none.bic;
  for (const FitResult& c : out.candidates)
    if (c.found && c.score.bic < best) best = c.score.bic, out.type = c.type;
  // the winner on a quadric tried as its cylinder and sphere (it can only gain)
  for (FitResult& c : out.candidates)
    if (out.type == c.type)
      c = staged::specialized(region, std::move(c), options.fit, nulls, points), best = std::min(best, c.score.bic);
  double second = out.type ? out.none.bic : std::numeric_limits<double>::infinity();
  for (const FitResult& c : out.candidates) {
    const bool refused = !c.found && c.score.bic < out.none.bic;
    if (out.type == c.type || refused) continue;
    if (c.score.bic < second) second = c.score.bic, out.margin.runner_up_type = c.type;
  }
  // the winner measured exactly against its dense T^I; the others could not win: first-order
  // measures, and the BIC they had to be below (FitOptions::stop_hopeless)
  for (FitResult& c : out.candidates) {
    if (out.type == c.type)
      staged::measure_exactly(region, c, options.fit);
    else if (c.stopped_early)
      c.stop_bound = best;
  }
  out.margin.runner_up = second - best;
  out.margin.none = out.none.bic - best;
  out.ambiguous = out.margin.runner_up < options.ambiguity;
  if (std::optional<FitWarning> few = too_few_points(out, points.size())) {
    out.ambiguous = true;
    out.warnings.push_back(std::move(*few));
  } else if (second_look && out.type) {
    for (const FitResult& c : out.candidates) {
      if (out.type != c.type || !leaves_a_cluster(region, c, points)) continue;
      std::optional<FitWarning> more;
      without_progress(
          [&] { more = several_features(region, c, options); }); // (the second look reports no progress of its own)
      if (more) out.warnings.push_back(std::move(*more));
    }
  }
  out.time_s = seconds_since(t0);
  return out;
}

} // namespace

Recognition recognize(const Region& region, const RecognizeOptions& options) {
  validate(options.fit);
  if (!(options.ambiguity >= 0) || !std::isfinite(options.ambiguity))
    throw InvalidArgument("RecognizeOptions::ambiguity " + message_number(options.ambiguity) +
                          ": expected a finite BIC difference of 0 or more");
  Recognition out;
  run_controlled(options.fit.control, [&] { out = recognized(region, options, true); });
  return out;
}

std::string to_string(const std::optional<TemplateType>& type) { return type ? to_string(*type) : std::string("none"); }

} // namespace ffit
