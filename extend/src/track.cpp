// Algorithm 2: a chain of instances of an extendable type, each refitted by BFGS on the data
// near its predicted pose through the template's own distances. One driver (`run_track`) runs
// every type; what is particular to one (its first instance, its region, its refit, its checks)
// is its extendable kind's (extendable.h), and the tree a track grows into is tree.cpp's.
#include "ffit/extend/track.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>

#include "ffit/distance/sampling.h"
#include "ffit/extend/bspline.h"
#include "ffit/extend/extendable.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"
#include "tracking.h"

namespace ffit {
namespace tracking {

using Clock = std::chrono::steady_clock;

std::vector<Vec3> InstanceModel::region(const TrackStep& s, double half_length, double reach) const {
  return kind.region(data, s, half_length, reach);
}

std::vector<double> InstanceModel::distances(const std::vector<Vec3>& pts, const TrackStep& s) const {
  Eigen::VectorXd d;
  s.instance->surface_distances(pts, d);
  return {d.data(), d.data() + d.size()};
}

TrackStep InstanceModel::fit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm,
                             Intrinsics mode) const {
  const InstanceFit f = kind.refit(pts, start, c, warm, mode);
  TrackStep s = start;
  s.instance = f.instance;
  const Pose pose = f.instance->pose();
  s.center = pose.center;
  s.axis = pose.axis().dot(start.axis) < 0 ? Vec3(-pose.axis()) : pose.axis();
  s.iterations = f.iterations;
  return s;
}

std::size_t InstanceModel::core_ahead(const std::vector<Vec3>& pts, const TrackStep& s) const {
  const std::function<bool(const Vec3&)> core = kind.in_core(s);
  std::size_t count = 0;
  for (const Vec3& p : pts) count += (p - s.center).dot(s.axis) > 0 && core(p);
  return count;
}

double InstanceModel::objective(const std::vector<Vec3>& pts, const TrackStep& s, double noise) const {
  if (pts.empty()) return 0;
  double sum = 0;
  for (double d : distances(pts, s)) sum += std::min(std::abs(d), 3 * noise);
  return sum / static_cast<double>(pts.size());
}

double segment_length(const TrackStep& s) {
  const double length = s.instance ? s.instance->kind().segment_length(*s.instance) : 0.0;
  return length > 0 ? length : 0.8 * s.local_radius();
}

bool inside_any(const Vec3& p, const std::vector<TrackStep>& steps) {
  for (const TrackStep& e : steps) {
    const Vec3 d = p - e.center;
    const double along = d.dot(e.axis), half = 0.5 * segment_length(e) + 0.25 * e.local_radius();
    if (std::abs(along) <= half && (d - along * e.axis).norm() < e.local_radius()) return true;
  }
  return false;
}

namespace {

// The path through centers P (columns) continued by `step` past its last center along a
// least-squares B-spline of `degree` on `spans` spans: the spline's tangent and curvature at its
// end (the second derivative by a difference of first ones), the path continued along the
// osculating circle to second order, turning no more than 30 degrees.
struct Continuation {
  Vec3 center, axis;
};
Continuation continue_path(const Eigen::MatrixXd& P, int degree, int spans, double step) {
  const BSplineCurve spline = BSplineCurve::least_squares(P, degree, spans);
  // the spline's parameter is the chord length over the centers, scaled to [0, 1]
  double chord = 0;
  for (Eigen::Index i = 1; i < P.cols(); ++i) chord += (P.col(i) - P.col(i - 1)).norm();
  const double du = step / std::max(chord, 1e-300);
  const Vec3 d1 = spline.derivative(1.0), d0 = spline.derivative(1.0 - du);
  const double speed = d1.norm();
  const Vec3 t = d1 / speed;
  Vec3 k = ((d1 - d0) / du - ((d1 - d0) / du).dot(t) * t) / (speed * speed); // curvature vector
  if (k.norm() * step > 0.5) k *= 0.5 / (k.norm() * step);
  const Vec3 last = P.col(P.cols() - 1);
  return {last + step * t + 0.5 * step * step * k, (t + step * k).normalized()};
}

// Predicts the next instance from the track so far (centers in order, the last one current): the
// center and axis, the intrinsics carried on (`ExtendableKind::carry_on`), the normal kept square to the new axis.
//
// The bspline estimator fits a B-spline to the last `window` centers by least squares. How
// smooth it should be depends on the data: an interpolant through centers that jitter across the
// path (a vessel's sections are not circles) turns its end tangent by tens of degrees, a stiff
// one lags where the curvature changes. So each step picks the (degree, spans) that would have
// predicted the last center best from the ones before it, then continues the path with it.
TrackStep predict(const ExtendableKind& kind, const std::vector<TrackStep>& so_far, double step, Estimator estimator,
                  int window) {
  const TrackStep& last = so_far.back();
  TrackStep c = last;
  if (estimator == Estimator::linear || static_cast<int>(so_far.size()) < 5) {
    c.center = last.center + step * last.axis;
  } else {
    const auto n =
        static_cast<Eigen::Index>(std::min<std::size_t>(so_far.size(), static_cast<std::size_t>(std::max(window, 5))));
    Eigen::MatrixXd P(3, n);
    for (Eigen::Index i = 0; i < n; ++i) P.col(i) = so_far[so_far.size() - static_cast<std::size_t>(n - i)].center;
    const Eigen::MatrixXd before = P.leftCols(n - 1);
    const double last_step = (P.col(n - 1) - P.col(n - 2)).norm();
    int best_degree = 2, best_spans = 1;
    double best = std::numeric_limits<double>::infinity();
    for (int degree : {2, 3})
      for (int spans = 1; degree + spans <= n - 2; spans *= 2) { // at least one point more than controls
        const double miss = (continue_path(before, degree, spans, last_step).center - P.col(n - 1)).norm();
        if (miss < best) best = miss, best_degree = degree, best_spans = spans;
      }
    const Continuation next = continue_path(P, best_degree, best_spans, step);
    c.center = next.center;
    c.axis = next.axis;
  }
  // the instance moved there, along the predicted axis, its normal kept square to it, a step long
  std::shared_ptr<FeatureTemplate> next = instances::with_length(
      *instances::moved(*last.instance, instances::pose_along(c.center, c.axis, last.normal())), step);
  kind.carry_on(*next, so_far);
  c.instance = next;
  return c;
}

// How far a track has got: its steps so far, and the data's points its steps have passed (each

// A step tracked: counted, the option's observer told, and the call's progress (control.h)
// reported as the larger of the steps so far against the most it may take (`max_steps` each way
// it goes) and the share of the data's points its steps have passed (a track through a scan of
// one tube or ridge passes all of them), short of 1 until it ends.
void step_done(const InstanceModel& model, const TrackOptions& o, const TrackStep& step, TrackProgress& done) {
  ++done.steps;
  done.covered += static_cast<double>(step.points) / (2 * model.half_length_per_step);
  if (o.progress) o.progress(step, done.steps);
  const double most = static_cast<double>(o.max_steps) * (o.direction ? 1 : 2);
  const double passed = done.covered / static_cast<double>(std::max<std::size_t>(model.data.size(), 1));
  report_progress(std::min(0.99, std::max(static_cast<double>(done.steps) / most, passed)));
}

} // namespace

Direction1 track_one_way(const InstanceModel& model, const TrackStep& first, const Vec3& travel, double step,
                         bool fixed_step, double noise, double gate, const TrackOptions& o, TrackProgress& counter,
                         const std::vector<TrackStep>& other, const std::vector<TrackStep>& avoid) {
  Direction1 out;
  std::vector<TrackStep> so_far{first};
  so_far.back().axis = travel.normalized();
  so_far.back().instance =
      instances::moved(*first.instance, instances::pose_along(first.center, travel, first.normal()));
  const double width0 = first.width(), size0 = first.local_radius();
  const std::size_t first_points = first.points;
  WarmStart warm;
  const std::size_t first_core = model.core_ahead(model.region(first, model.half_length_per_step * step), first);
  for (int k = 0; k < o.max_steps; ++k) {
    throw_if_stop_requested();
    const auto t0 = Clock::now();
    const TrackStep& last = so_far.back();
    // the step follows the local size (0.8 of it) unless it was given; the robust scale, the
    // points expected and the checks below follow the last instance's size
    const double grow = last.local_radius() / size0;
    const double step_k = fixed_step ? step : step * grow;
    const double c = std::max(3 * noise, 0.02 * last.width());
    const TrackStep pred = predict(model.kind, so_far, step_k, o.estimator, o.bspline_window);
    // The region: a short stretch either way of the prediction (for a tube half a step: a
    // straight instance on a bent tube sits off its centerline by about a third of the sagitta,
    // (length / 2)^2 / 2 rho). The data ends where it holds few points, or most of them behind
    // the predicted center; before stopping, regions three and six times as long are tried, to
    // bridge a gap in the data. (Not enough for a stretch of two radii with 80% of the points
    // missing: that still ends a track; see docs/limitations.md, "Tracking".)
    // (a region's points grow with the section's size and the step's length: the start's counts
    // are scaled by both)
    const double scale_points = grow * (fixed_step ? 1.0 : grow);
    // the points of a region ahead of the predicted center
    const auto ahead_of = [&](const std::vector<Vec3>& pts) {
      std::size_t ahead = 0;
      for (const Vec3& p : pts) ahead += (p - pred.center).dot(pred.axis) > 0;
      return static_cast<double>(ahead);
    };
    auto data_ends = [&](const std::vector<Vec3>& pts, double widen) {
      const double ahead = ahead_of(pts);
      return static_cast<double>(pts.size()) < std::max(20.0, scale_points * static_cast<double>(first_points) / 4) ||
             ahead < 0.3 * static_cast<double>(pts.size()) ||
             (model.kind.keeps_core() &&
              model.core_ahead(pts, pred) < 0.5 * widen * scale_points * static_cast<double>(first_core));
    };
    std::vector<Vec3> pts;
    bool ends = true;
    for (double widen : {1.0, 3.0, 6.0}) {
      pts = model.region(pred, widen * model.half_length_per_step * step_k);
      if (!(ends = data_ends(pts, widen))) break;
    }
    if (ends) {
      out.stopped_because = TrackStop::left_region;
      out.detail = "the data ends ahead of step " + std::to_string(k + 1) + " (" + std::to_string(pts.size()) +
                   " points about its prediction)";
      return out;
    }
    // a step refitted from the kind's simpler instance (`ExtendableKind::simpler`: a tube's round
    // section), where its fit departs from the instance two local radii back
    // (warm-started as a simpler step is: from the identity, BFGS's first step can take a
    // circle about a division's two branches)
    // (made only where it is asked for)
    std::shared_ptr<FeatureTemplate> simple;
    bool simple_made = false;
    const auto has_simpler = [&] {
      if (!simple_made) simple = model.kind.simpler(*pred.instance), simple_made = true;
      return simple != nullptr;
    };
    const auto simpler_fit = [&] {
      TrackStep from = pred;
      from.instance = simple;
      return model.fit(pts, from, c, o.warm_start ? &warm : nullptr, Intrinsics::one_scale);
    };
    TrackStep s = model.fit(pts, pred, c, o.warm_start ? &warm : nullptr);
    bool simplified = false;
    const std::size_t back =
        std::min<std::size_t>(so_far.size() - 1, static_cast<std::size_t>(std::ceil(2 * last.local_radius() / step_k)));
    if (model.kind.departs(*s.instance, *so_far[so_far.size() - 1 - back].instance) && has_simpler()) {
      s = simpler_fit();
      simplified = true;
    }
    const double last_width = last.width();
    // (the gate grows with the tube where it widens beyond its start: the noise measured there
    // holds the surface's own departure from the template, as much larger as the tube is)
    // (and so does the objective's cap, 3 noise levels: else a gate grown past it passes any fit)
    const double local_gate = gate * std::max(1.0, grow), local_noise = noise * std::max(1.0, grow);
    // the gate, and a fit that is not the predicted instance: a width far from the last one's
    // (more than 1.5 times it, or a third of the start's with a fixed step, as before), a center
    // that moved across the path by more than a width, no advance the way the estimator
    // predicted (the last fitted axis can swing where a tube branches)
    // (and where the data supports it: `ExtendableKind::unsupported`, a ridge's crest on the data
    // and its height within its points' spread)
    std::string why;
    const auto finish = [&](TrackStep& t) {
      if (t.axis.dot(last.axis) < 0) t.axis = -t.axis;
      t.points = pts.size();
      t.prediction_error = (t.center - pred.center).norm();
      t.objective = model.objective(pts, t, local_noise);
      const double width = t.width();
      const bool width_jumps = fixed_step ? !(width < 3 * width0) || !(width > width0 / 3)
                                          : !(width < 1.5 * last_width) || !(width > last_width / 1.5) ||
                                                !(width < 10 * width0) || !(width > width0 / 10);
      char text[200];
      if (!(t.objective <= local_gate))
        std::snprintf(text, sizeof text, "step %d's objective %.4g is over the gate %.4g", k + 1, t.objective,
                      local_gate);
      else if (width_jumps)
        std::snprintf(text, sizeof text, "step %d's width %.4g jumps from the last one's %.4g", k + 1, width,
                      last_width);
      else if (!(t.prediction_error < width))
        std::snprintf(text, sizeof text, "step %d's fit lies %.4g from its prediction, more than its width %.4g", k + 1,
                      t.prediction_error, width);
      else if (!((t.center - last.center).dot(pred.axis) >= 0.25 * step_k))
        std::snprintf(text, sizeof text, "step %d does not advance", k + 1);
      else
        text[0] = 0;
      why = text;
      if (why.empty()) {
        const std::string unsupported = model.kind.unsupported(model.data, pts, t, local_noise, model.spacing);
        if (!unsupported.empty()) why = "step " + std::to_string(k + 1) + ": " + unsupported;
      }
      return why.empty();
    };
    bool passes = finish(s);
    // a step that fails, not simpler already: once more from the simpler instance (where a vessel
    // widens into a division's merged lumen, a circle follows it where the ellipse does not)
    if (!passes && !simplified && !s.instance->kind().turns_freely(*s.instance) && has_simpler()) {
      TrackStep t = simpler_fit();
      if (finish(t)) s = t, passes = true;
    }
    // a step that fails once more from no warm start (the last step's inverse Hessian can lead
    // BFGS to another minimum where the tube changes fast: the aorta's trunk near its inlet)
    if (!passes && o.warm_start) {
      TrackStep t = model.fit(pts, pred, c, nullptr);
      if (finish(t)) s = t, passes = true;
    }
    s.time_s = seconds_since(t0);
    const double width = s.width();
    if (!passes) {
      // (a step that fails where the data ends within it, under 45% of its points ahead of the
      // predicted center, is the data's end: an open end's last ring of wall fits no instance of
      // the segment's length, and its objective rises past the gate there)
      out.stopped_because =
          ahead_of(pts) < 0.45 * static_cast<double>(pts.size()) ? TrackStop::left_region : TrackStop::gate;
      out.detail = out.stopped_because == TrackStop::gate
                       ? why
                       : "the data ends within step " + std::to_string(k + 1) + " (" + why + ")";
      return out;
    }
    // closed: back at the start, heading the way the track began; or, on the way back, onto the
    // steps of the way ahead (the loop closed between their ends)
    const double near = std::max(0.75 * step_k, 0.5 * width);
    bool meets = false;
    if (so_far.size() >= 3)
      for (const TrackStep& f : other) // (not the way ahead's first steps, next to the start)
        meets = meets || ((f.center - first.center).norm() > 2 * near && (s.center - f.center).norm() < near &&
                          std::abs(s.axis.dot(f.axis)) > 0.5);
    if ((so_far.size() >= 6 && (s.center - first.center).norm() < near && s.axis.dot(so_far.front().axis) > 0.5) ||
        meets) {
      out.stopped_because = TrackStop::closed_loop;
      out.closed = true;
      return out;
    }
    // a branch that runs into a tube already tracked (its parent, where it leaves it) ends there
    if (!avoid.empty() && inside_any(s.center, avoid)) {
      out.stopped_because = TrackStop::junction;
      return out;
    }
    so_far.push_back(s);
    out.steps.push_back(s);
    step_done(model, o, s, counter);
  }
  out.stopped_because = TrackStop::max_steps;
  return out;
}

namespace {

// The point spacing: the median distance to the nearest other point at another position, over a
// sample (duplicated points, as in an unwelded mesh, do not make it zero), over the points of the
// sample that are not in a part sampled far more densely than the rest where there is one (their
// 8th neighbour closer than a third of the surface's typical one, `surface_sampling`): a patch
// scanned again and again does not set the spacing of the rest.
double point_spacing(const PointSetDistance& data) {
  std::vector<double> nn, kth;
  std::vector<Vec3> at;
  const std::size_t stride = std::max<std::size_t>(1, data.size() / 500);
  for (std::size_t i = 0; i < data.size(); i += stride) {
    const std::vector<std::size_t> near = data.nearest(data.point(i), 8);
    for (std::size_t j : near) {
      const double d = (data.point(j) - data.point(i)).norm();
      if (d > 0) {
        nn.push_back(d);
        kth.push_back((data.point(near.back()) - data.point(i)).norm());
        at.push_back(data.point(i));
        break;
      }
    }
  }
  const SurfaceSampling sampling = surface_sampling(at, kth);
  std::vector<double> rest;
  for (std::size_t k = 0; k < nn.size(); ++k)
    if (!(kth[k] < dense_share_of_kth * sampling.kth)) rest.push_back(nn[k]);
  // (where the dense points are as large a share of the sample as thin_dense_parts thins)
  const bool dense = sampling.dense_parts &&
                     static_cast<double>(nn.size() - rest.size()) > thinned_share * static_cast<double>(nn.size());
  return std::max(median(dense && !rest.empty() ? rest : nn), 1e-12);
}

void check_start(const PointSetDistance& data, const Vec3& start, double spacing, const char* what,
                 const std::string& source) {
  if (!start.allFinite()) throw InvalidArgument("the start point must be finite");
  const double off = data.closest(start).distance;
  // (a start on a tube's axis lies a radius from its wall: the start fit grows balls to 200 spacings)
  if (off > 150 * spacing) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "the start point lies %.4g from the nearest data point (over 150 point spacings): not %s", off, what);
    throw InvalidInput(source, text);
  }
}

// Algorithm 2 from a first instance: the noise and the step from it, then both ways (or the

Track run_track(const InstanceModel& model, TrackStep first, const Vec3& start, double spacing, const TrackOptions& o,
                Clock::time_point t0, const std::string& source) {
  Track track;
  track.type = model.kind.type();
  const double width0 = first.width();
  // noise: the MAD of the distances across the start, refitting with the scale it gives, twice;
  // the region gathered again about each refit (a tube's elliptic section, found in the first,
  // reaches beyond the round start's region)
  // (the first reaches further: a round start on an elliptic tube may sit off its centre, on a
  // stretch of its wall)
  std::vector<Vec3> region = model.region(first, model.half_length_per_step * instances::step_for(o, first), 2.0);
  double noise = 0.1 * spacing, c = 0.1 * width0;
  for (int pass = 0; pass < 3 && region.size() >= 20; ++pass) {
    first = model.fit(region, first, c);
    first.instance = instances::with_length(*first.instance, instances::step_for(o, first));
    if (pass == 2) break; // (the third fit is on the region of the second's section)
    region = model.region(first, model.half_length_per_step * instances::step_for(o, first));
    std::vector<double> d = model.distances(region, first);
    const double m = median(d);
    for (double& x : d) x = std::abs(x - m);
    noise = std::max(1.4826 * median(d), 0.1 * spacing);
    c = std::max(3 * noise, 0.02 * first.width());
  }
  // the first instance where its data supports it (`ExtendableKind::unsupported`: a ridge's crest
  // on the data and its height within its points' spread, checked at the start's search on its own
  // ball, and here again on the strip and noise the steps are judged by, which the search did not
  // have)
  {
    const std::string why = model.kind.unsupported(model.data, region, first, noise, spacing);
    if (!why.empty())
      throw InvalidInput(source, "no " + to_string(model.kind.type()) + " fits the data near the start point: " + why);
  }
  track.step = instances::step_for(o, first);
  // the first instance sits across the start
  first.center += (start - first.center).dot(first.axis) * first.axis;
  first.instance = instances::moved(*first.instance, instances::pose_along(first.center, first.axis, first.normal()));
  first.index = 0;
  first.iterations = 0;
  first.points = region.size();
  track.noise = noise;
  track.gate = o.gate > 0 ? o.gate : 2.5 * noise;
  first.objective = model.objective(region, first, noise);
  first.time_s = seconds_since(t0);
  TrackProgress counter;
  step_done(model, o, first, counter);

  // ahead: the given direction's side, else the side where the axis's largest component is
  // positive (the fitted axis's sign is arbitrary: a rounding decided it, and a closed loop
  // went round the other way at another scale of the data)
  Vec3 ahead = first.axis;
  Eigen::Index largest = 0;
  ahead.cwiseAbs().maxCoeff(&largest);
  if (ahead[largest] < 0) ahead = -ahead;
  if (o.direction && o.direction->norm() > 0 && o.direction->dot(ahead) < 0) ahead = -ahead;
  first.axis = ahead;
  first.instance = instances::moved(*first.instance, instances::pose_along(first.center, ahead, first.normal()));
  // the first instance must be the type's (`ExtendableKind::not_at_start`: a tube seen round), over a
  // stretch of at least a radius (a short step's slab may hold one ring of a mesh's vertices)
  const double slab = std::max(model.half_length_per_step * track.step, 0.5 * first.local_radius());
  const std::string unseen = model.kind.not_at_start(model.data, first, slab);
  const bool seen = unseen.empty();
  Direction1 forward;
  forward.stopped_because = TrackStop::gate;
  forward.detail = unseen;
  if (seen) forward = track_one_way(model, first, ahead, track.step, o.step > 0, noise, track.gate, o, counter);
  Direction1 backward;
  if (!seen) backward.stopped_because = TrackStop::gate, backward.detail = forward.detail;
  if (seen && !o.direction && !forward.closed) {
    TrackStep back = first;
    back.axis = -ahead;
    back.instance = instances::moved(*first.instance, instances::pose_along(first.center, -ahead, first.normal()));
    backward = track_one_way(model, back, -ahead, track.step, o.step > 0, noise, track.gate, o, counter, forward.steps);
  }
  for (auto it = backward.steps.rbegin(); it != backward.steps.rend(); ++it) {
    TrackStep s = *it;
    s.axis = -s.axis;
    s.instance = instances::moved(*s.instance, instances::pose_along(s.center, s.axis, s.normal()));
    track.steps.push_back(s);
  }
  track.steps.push_back(first);
  for (const TrackStep& s : forward.steps) track.steps.push_back(s);
  for (std::size_t i = 0; i < track.steps.size(); ++i) track.steps[i].index = static_cast<int>(i);
  track.closed = forward.closed || backward.closed;
  track.stopped_because = forward.stopped_because;
  track.stopped_back = backward.stopped_because;
  track.stop_detail = forward.detail;
  track.stop_detail_back = backward.detail;
  for (std::size_t i = 1; i < track.steps.size(); ++i)
    track.length += (track.steps[i].center - track.steps[i - 1].center).norm();
  if (track.closed && track.steps.size() > 1)
    track.length += (track.steps.front().center - track.steps.back().center).norm();
  track.time_s = seconds_since(t0);
  return track;
}

} // namespace
} // namespace tracking

using namespace tracking;

double TrackStep::value(const std::string& name) const {
  if (!instance) throw InvalidArgument("a track step without its instance has no '" + name + "'");
  const std::vector<std::string> names = instance->parameter_names();
  const Eigen::VectorXd q = instance->parameters();
  for (std::size_t i = 6; i < names.size(); ++i)
    if (names[i] == name) return q[static_cast<Eigen::Index>(i)];
  // a name the kind scales several parameters by (a tube's "radius"): their mean
  for (const auto& [alias, members] : instance->kind().scale_aliases()) {
    if (alias != name) continue;
    double sum = 0;
    for (const std::string& m : members) sum += value(m);
    return sum / static_cast<double>(members.size());
  }
  throw InvalidArgument("a " + instance->name() + " has no parameter '" + name + "'");
}

double TrackStep::local_radius() const { return instance ? instance->kind().step_size(*instance) : 0.0; }

double TrackStep::width() const {
  if (!instance) return 0;
  const std::vector<ParameterSpec>& specs = instance->kind().intrinsics();
  const Eigen::VectorXd q = instance->parameters();
  for (std::size_t i = 0; i < specs.size(); ++i)
    if (specs[i].role == ParameterRole::extent) return q[6 + static_cast<Eigen::Index>(i)];
  return 0;
}

namespace {

// A track of `kind` from `start`: its first instance laid out a step long, Algorithm 2 from it,
// and (where the kind branches and the options ask) the tree grown from that track.
Track tracked(const ExtendableKind& kind, const PointSetDistance& data, const Vec3& start, const TrackOptions& o,
              const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < kind.least_points())
    throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a " + to_string(kind.type()) +
                                   " needs at least " + std::to_string(kind.least_points()));
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, kind.start_lies().c_str(), source);
  TrackStep first = kind.first_instance(data, start, spacing, o, source);
  // the instance's length is the step (docs/templates.md's segment length)
  first.instance = instances::with_length(*first.instance, instances::step_for(o, first));
  const InstanceModel model{data, kind, kind.half_length_per_step(), spacing};
  Track out = run_track(model, first, start, spacing, o, t0, source);
  if (o.branches && kind.branches() && !out.closed) {
    grow_tree(model, spacing, o, source, out);
    out.time_s = seconds_since(t0);
  }
  return out;
}

// The kind of an extendable type. \throw InvalidArgument for one that is not.
const ExtendableKind& extendable(TemplateType type) {
  const ExtendableKind* kind = extendable_kind(type);
  if (!kind) throw InvalidArgument("a " + to_string(type) + " is not extended along a track");
  return *kind;
}

// A step moved by the similarity `world = o + s R local`.
void move_step(TrackStep& step, const Mat3& R, const Vec3& o, double s) {
  step.center = o + s * R * step.center;
  step.axis = R * step.axis;
  if (step.instance) step.instance = std::shared_ptr<FeatureTemplate>(transformed(*step.instance, R, o, s));
  step.objective *= s, step.prediction_error *= s;
}

// A track of points in their working frame: the points moved into it, the options' lengths
// scaled into it, each step the progress callback sees and the track moved back.
Track tracked_in_frame(const ExtendableKind& kind, const std::vector<Point>& points, const Vec3& start,
                       const TrackOptions& o, const std::string& source) {
  validate(o);
  check_far_points(points, robust_frame(points), source);
  const Frame frame = working_frame(points);
  Track out;
  run_controlled(o.control, [&] {
    std::vector<Point> local = points;
    for (Point& p : local) p = to_point(frame.to_local(to_eigen(p)));
    TrackOptions lo = o;
    lo.control = {};
    lo.step /= frame.scale, lo.gate /= frame.scale;
    if (o.progress)
      lo.progress = [&](const TrackStep& step, int count) {
        TrackStep world = step;
        move_step(world, Mat3::Identity(), frame.offset, frame.scale);
        o.progress(world, count);
      };
    const PointSetDistance data(std::move(local));
    out = transformed(tracked(kind, data, frame.to_local(start), lo, source), Mat3::Identity(), frame.offset,
                      frame.scale);
  });
  return out;
}

} // namespace

Track transformed(const Track& track, const Mat3& R, const Vec3& o, double s) {
  Track out = track;
  const auto move = [&](TrackStep& step) { move_step(step, R, o, s); };
  for (TrackStep& step : out.steps) move(step);
  for (TrackBranch& b : out.branches)
    for (TrackStep& step : b.steps) move(step);
  for (TrackJunction& j : out.junctions) j.center = o + s * R * j.center;
  out.noise *= s, out.step *= s, out.gate *= s, out.length *= s;
  return out;
}

Track to_frame(const Track& track, const Vec3& offset, double scale) {
  // moved, then scaled: (c - offset) / scale stays exact for a track far from the origin
  Track local = transformed(track, Mat3::Identity(), -offset, 1.0);
  if (std::isfinite(1 / scale)) return transformed(local, Mat3::Identity(), Vec3::Zero(), 1 / scale);
  for (int half = 0; half < 2; ++half) local = transformed(local, Mat3::Identity(), Vec3::Zero(), 1 / std::sqrt(scale));
  return local;
}

std::string to_string(TrackStop stop) {
  switch (stop) {
    case TrackStop::none:
      return "";
    case TrackStop::gate:
      return "gate";
    case TrackStop::left_region:
      return "left_region";
    case TrackStop::max_steps:
      return "max_steps";
    case TrackStop::closed_loop:
      return "closed_loop";
    case TrackStop::junction:
      return "junction";
  }
  return "";
}

std::string to_string(Estimator e) { return e == Estimator::linear ? "linear" : "bspline"; }

Estimator estimator_from_string(const std::string& name) {
  if (name == "linear") return Estimator::linear;
  if (name == "bspline") return Estimator::bspline;
  throw InvalidArgument("unknown estimator '" + name + "' (linear or bspline)");
}

void validate(const TrackOptions& o) {
  if (!(o.step >= 0) || !std::isfinite(o.step))
    throw InvalidArgument("TrackOptions::step " + message_number(o.step) +
                          ": expected 0 (0.8 of the local radius) or a finite positive length");
  if (!(o.gate >= 0) || !std::isfinite(o.gate))
    throw InvalidArgument("TrackOptions::gate " + message_number(o.gate) +
                          ": expected 0 (2.5 noise levels) or a finite positive objective");
  if (o.max_steps < 1 || o.max_steps > 100000)
    throw InvalidArgument("TrackOptions::max_steps " + std::to_string(o.max_steps) +
                          ": expected a whole number from 1 to 100000");
  if (o.bspline_window < 5 || o.bspline_window > 1000)
    throw InvalidArgument("TrackOptions::bspline_window " + std::to_string(o.bspline_window) +
                          ": expected a whole number from 5 to 1000");
  if (o.direction && !(o.direction->allFinite() && o.direction->norm() > 0))
    throw InvalidArgument("TrackOptions::direction: expected a finite vector other than zero");
  if (o.control.threads < 0 || o.control.threads > 65536)
    throw InvalidArgument("TrackOptions::control.threads " + std::to_string(o.control.threads) +
                          ": expected a whole number from 0 to 65536");
}

Track extend(TemplateType type, const PointSetDistance& data, const Vec3& start, const TrackOptions& o,
             const std::string& source) {
  const ExtendableKind& kind = extendable(type);
  validate(o);
  Track out;
  run_controlled(o.control, [&] { out = tracked(kind, data, start, o, source); });
  return out;
}

Track extend(TemplateType type, const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
             const std::string& source) {
  return tracked_in_frame(extendable(type), points, start, o, source);
}

} // namespace ffit
