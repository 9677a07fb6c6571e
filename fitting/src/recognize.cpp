// Recognition (Algorithm 1) with a stated model-selection rule: every type fitted, each scored
// with its base alone on the same points, and the hypothesis with the smallest BIC chosen.
#include <chrono>
#include <cmath>
#include <limits>

#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "staged.h"

namespace ffit {

namespace {

// recognize's work, inside its controlled call.
Recognition recognized(const Region& region, const RecognizeOptions& options) {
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
    if (out.type == c.type) c = staged::specialized(region, std::move(c), options.fit, nulls, points), best = std::min(best, c.score.bic);
  double second = out.type ? out.none.bic : std::numeric_limits<double>::infinity();
  for (const FitResult& c : out.candidates) {
    const bool refused = !c.found && c.score.bic < out.none.bic;
    if (out.type == c.type || refused) continue;
    if (c.score.bic < second) second = c.score.bic, out.margin.runner_up_type = c.type;
  }
  // the winner measured exactly against its dense T^I; the others could not win: first-order
  // measures, and the BIC they had to be below (FitOptions::stop_hopeless)
  for (FitResult& c : out.candidates) {
    if (out.type == c.type) staged::measure_exactly(region, c, options.fit);
    else if (c.stopped_early) c.stop_bound = best;
  }
  out.margin.runner_up = second - best;
  out.margin.none = out.none.bic - best;
  out.ambiguous = out.margin.runner_up < options.ambiguity;
  out.time_s = seconds_since(t0);
  return out;
}

} // namespace

Recognition recognize(const Region& region, const RecognizeOptions& options) {
  validate(options.fit);
  if (!(options.ambiguity >= 0) || !std::isfinite(options.ambiguity))
    throw InvalidArgument("RecognizeOptions::ambiguity " + message_number(options.ambiguity) + ": expected a finite BIC difference of 0 or more");
  Recognition out;
  run_controlled(options.fit.control, [&] { out = recognized(region, options); });
  return out;
}

std::string to_string(const std::optional<TemplateType>& type) { return type ? to_string(*type) : std::string("none"); }

} // namespace ffit
