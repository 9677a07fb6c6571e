// Algorithm 2 for tubes and ridges: a chain of instances (TubeTemplate and RidgeTemplate), each
// refitted by BFGS on the data near its predicted pose through the template's own distances. One
// driver (`track`) runs both; an `InstanceModel` holds where each finds its data.
#include "ffit/extend/track.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <Eigen/Eigenvalues>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/bfgs.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace {

using Clock = std::chrono::steady_clock;

// ---- instances ----------------------------------------------------------------------------------

// A pose with `axis` as its axis exactly and the normal nearest `normal_hint` square to it.
Pose pose_along(const Vec3& center, const Vec3& axis, const Vec3& normal_hint) {
  const Vec3 u = axis.normalized();
  Vec3 n = normal_hint - normal_hint.dot(u) * u;
  n = n.norm() > 1e-9 ? Vec3(n.normalized()) : any_perpendicular(u);
  return Pose::from_axes(center, n, u);
}

// An instance moved to a pose, its intrinsics kept; a patch (a ridge's strip) centred on it
// along its axis.
std::shared_ptr<FeatureTemplate> moved(const FeatureTemplate& t, const Pose& pose) {
  std::shared_ptr<FeatureTemplate> out = t.clone();
  Eigen::VectorXd q = t.parameters();
  q.head<3>() = pose.center, q.segment<3>(3) = pose.rotation;
  out->set_parameters(q);
  if (Patch* patch = out->base_patch()) patch->center = pose.center, patch->reference = pose.axis();
  return out;
}

// What one step's fit hands the next: BFGS's final inverse Hessian (the next local problem is
// nearly the same, in the same coordinates: each is set in the frame of its predicted instance,
// whose normal is carried along the path).
struct WarmStart {
  Eigen::MatrixXd inverse_hessian;
};

struct InstanceFit {
  std::shared_ptr<FeatureTemplate> instance;
  double loss = 0; // mean Welsch loss, in units of c/2 (0 perfect, 1 every point far)
  int iterations = 0;
};

// Refits an instance to points with Welsch's loss `1 - exp(-d^2 / c^2)` of the instance's
// `surface_distances`, in the frame of `start`: the origin's offsets across the axis and along the
// normal (it does not slide along the path), a small rotation, and the intrinsics (a height as an
// offset, an extent through its logarithm), lengths in units of the start's width (of the size 1
// at any scale of the data, as BFGS's tolerances expect). A rotation that leaves the instance
// the same (a tube's, about its axis) has no gradient and stays 0. `warm` (optional) is read and
// updated.
InstanceFit refit(const std::vector<Vec3>& world, const FeatureTemplate& start, double width, double c, WarmStart* warm = nullptr) {
  const Pose frame = start.pose();
  std::vector<Vec3> pts;
  pts.reserve(world.size());
  for (const Vec3& p : world) pts.push_back(frame.to_local(p));
  const std::shared_ptr<FeatureTemplate> local = moved(start, Pose{});
  const std::vector<ParameterSpec>& specs = start.kind().intrinsics();
  const Eigen::VectorXd q0 = local->parameters();
  const auto K = static_cast<Eigen::Index>(specs.size());
  const Eigen::Index N = 5 + K;
  const auto q_of = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd q(6 + K);
    q << 0, width * x[0], width * x[1], x[2], x[3], x[4], q0.tail(K);
    for (Eigen::Index k = 0; k < K; ++k)
      q[6 + k] = specs[static_cast<std::size_t>(k)].role == ParameterRole::height ? q0[6 + k] + width * x[5 + k] : q0[6 + k] * std::exp(x[5 + k]);
    return q;
  };
  const double n = static_cast<double>(std::max<std::size_t>(pts.size(), 1));
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const Eigen::VectorXd q = q_of(x);
    local->set_parameters(q);
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    local->surface_distances(pts, d, &J);
    const Eigen::ArrayXd e = (-(d.array() / c).square()).exp();
    // d loss / d q for loss = 1 - exp(-d^2 / c^2)
    const Eigen::VectorXd gq = J.transpose() * (2 / (c * c) * d.array() * e).matrix();
    g.resize(N);
    g << width * gq[1], width * gq[2], gq[3], gq[4], gq[5], gq.tail(K);
    for (Eigen::Index k = 0; k < K; ++k)
      g[5 + k] *= specs[static_cast<std::size_t>(k)].role == ParameterRole::height ? width : q[6 + k];
    g /= n;
    return (1 - e).sum() / n;
  };
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-9;
  bo.f_tolerance = 1e-12;
  if (warm && warm->inverse_hessian.rows() == N) bo.inverse_hessian = warm->inverse_hessian;
  const BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(N), bo);
  if (warm) warm->inverse_hessian = r.inverse_hessian;
  local->set_parameters(q_of(r.x));
  InstanceFit out;
  out.instance = std::shared_ptr<FeatureTemplate>(transformed(*local, frame.matrix(), frame.center, 1.0));
  if (Patch* patch = out.instance->base_patch()) *patch = *start.base_patch();
  out.loss = r.f;
  out.iterations = r.iterations;
  return out;
}

// A tube instance: a cylinder segment of the step's length.
std::shared_ptr<FeatureTemplate> tube_instance(const Vec3& center, const Vec3& axis, double radius, double length) {
  return std::make_shared<TubeTemplate>(TubeParams{pose_along(center, axis, any_perpendicular(axis)), radius}, length);
}

// A circle through points projected across an axis (Kasa's algebraic fit): a start for
// `fit_cylinder` from any patch of the wall.
struct Circle {
  Vec3 center = Vec3::Zero(), axis = Vec3::UnitX();
  double radius = 1;
};
Circle circle_start(const std::vector<Vec3>& pts, const Vec3& axis, const Vec3& origin) {
  const Vec3 u = axis.normalized(), e1 = any_perpendicular(u), e2 = u.cross(e1);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(pts.size()), 3);
  Eigen::VectorXd b(static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double x = (pts[i] - origin).dot(e1), y = (pts[i] - origin).dot(e2);
    A.row(static_cast<Eigen::Index>(i)) << x, y, 1;
    b[static_cast<Eigen::Index>(i)] = -(x * x + y * y);
  }
  const Eigen::Vector3d s = A.colPivHouseholderQr().solve(b);
  Circle c;
  c.axis = u;
  c.center = origin - 0.5 * s[0] * e1 - 0.5 * s[1] * e2;
  c.radius = std::sqrt(std::max(0.25 * (s[0] * s[0] + s[1] * s[1]) - s[2], 1e-300));
  return c;
}

std::vector<Vec3> gather(const PointSetDistance& data, const std::vector<std::size_t>& idx) {
  std::vector<Vec3> pts;
  pts.reserve(idx.size());
  for (std::size_t i : idx) pts.push_back(data.point(i));
  return pts;
}

// The points near a tube instance: within `half_length` along the axis of `center` and within
// `reach` of the axis.
std::vector<Vec3> local_region(const PointSetDistance& data, const Vec3& center, const Vec3& axis, double half_length, double reach) {
  std::vector<Vec3> out;
  for (std::size_t i : data.within(center, std::hypot(half_length, reach))) {
    const Vec3 d = data.point(i) - center;
    const double along = d.dot(axis);
    if (std::abs(along) <= half_length && (d - along * axis).norm() <= reach) out.push_back(data.point(i));
  }
  return out;
}

// The instance at the start: balls of growing size around the start, a tube from each of the
// three principal directions of the points in it (from Kasa's circle across), the best kept;
// done when the ball is 1.5 times the radius it finds. The instance's length is `length`.
TrackStep fit_start(const PointSetDistance& data, const Vec3& start, double spacing, double length, const std::string& source) {
  TrackStep best;
  bool found = false;
  for (double R = 6 * spacing; R < 200 * spacing; R *= 1.6) {
    const std::vector<Vec3> pts = gather(data, data.within(start, R));
    if (pts.size() < 30) continue;
    if (pts.size() > 20000) break;
    Vec3 m = Vec3::Zero();
    for (const Vec3& p : pts) m += p;
    m /= static_cast<double>(pts.size());
    Mat3 C = Mat3::Zero();
    for (const Vec3& p : pts) C += (p - m) * (p - m).transpose();
    const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    InstanceFit fit;
    fit.loss = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const Circle c0 = circle_start(pts, es.eigenvectors().col(k), m);
      if (!(c0.radius > 0.5 * spacing) || !(c0.radius < 4 * R)) continue;
      const InstanceFit f = refit(pts, *tube_instance(c0.center, c0.axis, c0.radius, length), c0.radius, 0.2 * c0.radius);
      if (f.loss < fit.loss) fit = f;
    }
    if (!std::isfinite(fit.loss)) continue;
    found = true;
    // the center on the axis across the start (it is free to slide along the axis)
    const Pose pose = fit.instance->pose();
    const Vec3 axis = pose.axis();
    best.center = pose.center + (start - pose.center).dot(axis) * axis;
    best.axis = axis;
    best.instance = moved(*fit.instance, Pose{best.center, pose.rotation});
    if (R >= 1.5 * best.width() && pts.size() >= 150) break;
  }
  if (!found) throw InvalidInput(source, "no tube fits the data near the start point");
  return best;
}

// ---- ridges ------------------------------------------------------------------------------------

// Points near a ridge instance: within `half_length` of its center along its axis, `reach` across
// it, and a band about the ridge's height along its normal.
std::vector<Vec3> ridge_region(const PointSetDistance& data, const TrackStep& s, double half_length) {
  const Pose pose = Pose::from_axes(s.center, s.normal(), s.axis);
  const double w = s.width(), h = s.value("height");
  const double reach = 2.0 * w;
  const double lo = std::min(0.0, h) - 0.75 * w, hi = std::max(0.0, h) + 0.75 * w;
  std::vector<Vec3> out;
  for (std::size_t i : data.within(s.center, std::sqrt(half_length * half_length + reach * reach + std::max(lo * lo, hi * hi)))) {
    const Vec3 l = pose.to_local(data.point(i));
    if (std::abs(l.x()) <= half_length && std::abs(l.y()) <= reach && l.z() >= lo && l.z() <= hi) out.push_back(data.point(i));
  }
  return out;
}

// The first ridge instance: Algorithm 1's ridge-versus-plane test on balls of growing size
// around the start, until the ball holds the ridge's whole foot with flat ground either side
// (radius at least 2.5 half-widths).
TrackStep fit_ridge_start(const PointSetDistance& data, const Vec3& start, double spacing, double length, Engine engine,
                          const std::string& source) {
  std::optional<TrackStep> found;
  for (double R = 8 * spacing; R < 300 * spacing; R *= 1.5) {
    const std::vector<std::size_t> idx = data.within(start, R);
    if (idx.size() < 60) continue;
    if (idx.size() > 40000) break;
    Geometry g;
    g.points.reserve(idx.size());
    for (std::size_t i : idx) g.points.push_back(to_point(data.point(i)));
    Region region;
    try {
      region = prepare_region(g, source, engine);
    } catch (const InvalidInput&) { // a small ball of collinear or identical points: grow it
      continue;
    }
    // a ridge only where it explains the ball clearly better than a plane (Algorithm 1's test)
    RecognizeOptions ro;
    ro.types = {TemplateType::ridge};
    ro.fit.engine = engine;
    const Recognition rec = recognize(region, ro);
    if (rec.type != TemplateType::ridge) continue;
    const auto* ridge = dynamic_cast<const RidgeTemplate*>(rec.candidates.front().fitted.get());
    if (ridge == nullptr) continue;
    const RidgeParams& p = ridge->params;
    TrackStep s;
    s.axis = p.pose.axis();
    s.center = p.pose.center + (start - p.pose.center).dot(s.axis) * s.axis; // across the start
    // the instance on the strip of its region: a step long, two half-widths either side
    auto instance = std::make_shared<RidgeTemplate>(*ridge);
    instance->patch.length_x = length, instance->patch.length_y = 4 * p.half_width;
    s.instance = moved(*instance, Pose{s.center, p.pose.rotation});
    const double noise = region.noise * region.scale;
    // a ridge of the surface inside the ball, the start over its foot and near its surface
    const Vec3 l = p.pose.to_local(start);
    Eigen::VectorXd d;
    s.instance->surface_distances({start}, d);
    if (!(p.half_width > 2 * spacing) || !(std::abs(p.height) > 4 * noise) || !(p.half_width < R) || !(std::abs(p.height) < R) ||
        !(std::abs(l.y()) < p.half_width) || !(std::abs(d[0]) < 0.25 * p.half_width))
      continue;
    found = s;
    if (R >= 2.5 * p.half_width) break;
  }
  if (!found) throw InvalidInput(source, "no ridge fits the data near the start point");
  return *found;
}

// ---- the driver -----------------------------------------------------------------------------------

// What Algorithm 2 needs from the type it tracks: where an instance's data lies, and (for a
// ridge) the part of it that must stay covered ahead. Distances and refits are the instance's.
struct InstanceModel {
  const PointSetDistance& data;
  TemplateType type;
  double half_length_per_step; // the local region reaches this many steps either way of the center

  std::vector<Vec3> region(const TrackStep& s, double half_length) const {
    if (type == TemplateType::ridge) return ridge_region(data, s, half_length);
    return local_region(data, s.center, s.axis, half_length, 1.6 * s.width());
  }
  std::vector<double> distances(const std::vector<Vec3>& pts, const TrackStep& s) const {
    Eigen::VectorXd d;
    s.instance->surface_distances(pts, d);
    return {d.data(), d.data() + d.size()};
  }
  // Refits `start` on `pts` with the robust scale c: the instance, and the path's center and axis.
  TrackStep fit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm = nullptr) const {
    const InstanceFit f = refit(pts, *start.instance, start.width(), c, warm);
    TrackStep s = start;
    s.instance = f.instance;
    const Pose pose = f.instance->pose();
    s.center = pose.center;
    s.axis = pose.axis().dot(start.axis) < 0 ? Vec3(-pose.axis()) : pose.axis();
    s.iterations = f.iterations;
    return s;
  }
  // The points of the instance's core ahead of its center: for a ridge those over its foot
  // (|y| < w), which must stay covered as the ridge leaves the data across a border at a slant
  // (a ridge's region keeps most of its points while half its foot is gone); for a tube all.
  std::size_t core_ahead(const std::vector<Vec3>& pts, const TrackStep& s) const {
    std::size_t count = 0;
    const Vec3 across = s.normal().cross(s.axis);
    const double w = s.width();
    for (const Vec3& p : pts)
      count += (p - s.center).dot(s.axis) > 0 && (type != TemplateType::ridge || std::abs((p - s.center).dot(across)) < w);
    return count;
  }
  // The mean |distance| of the points, each capped at 3 noise levels.
  double objective(const std::vector<Vec3>& pts, const TrackStep& s, double noise) const {
    if (pts.empty()) return 0;
    double sum = 0;
    for (double d : distances(pts, s)) sum += std::min(std::abs(d), 3 * noise);
    return sum / static_cast<double>(pts.size());
  }
};

struct Direction1 {
  std::vector<TrackStep> steps; // after the start, in tracking order
  TrackStop stopped_because = TrackStop::none;
  bool closed = false;
};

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
// center and axis, the intrinsics carried over, the normal kept square to the new axis.
//
// The bspline estimator fits a B-spline to the last `window` centers by least squares. How
// smooth it should be depends on the data: an interpolant through centers that jitter across the
// path (a vessel's sections are not circles) turns its end tangent by tens of degrees, a stiff
// one lags where the curvature changes. So each step picks the (degree, spans) that would have
// predicted the last center best from the ones before it, then continues the path with it.
TrackStep predict(const std::vector<TrackStep>& so_far, double step, Estimator estimator, int window) {
  const TrackStep& last = so_far.back();
  TrackStep c = last;
  if (estimator == Estimator::linear || static_cast<int>(so_far.size()) < 5) {
    c.center = last.center + step * last.axis;
  } else {
    const auto n = static_cast<Eigen::Index>(std::min<std::size_t>(so_far.size(), static_cast<std::size_t>(std::max(window, 5))));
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
  // the instance moved there, along the predicted axis, its normal kept square to it
  c.instance = moved(*last.instance, pose_along(c.center, c.axis, last.normal()));
  return c;
}

Direction1 track_one_way(const InstanceModel& model, const TrackStep& first, const Vec3& travel, double step, double noise,
                         double gate, const TrackOptions& o, int& counter, const std::vector<TrackStep>& other = {}) {
  Direction1 out;
  std::vector<TrackStep> so_far{first};
  so_far.back().axis = travel.normalized();
  so_far.back().instance = moved(*first.instance, pose_along(first.center, travel, first.normal()));
  const double width0 = first.width();
  const double c = std::max(3 * noise, 0.02 * width0);
  const std::size_t first_points = first.points;
  WarmStart warm;
  const std::size_t first_core = model.core_ahead(model.region(first, model.half_length_per_step * step), first);
  for (int k = 0; k < o.max_steps; ++k) {
    throw_if_stop_requested();
    const auto t0 = Clock::now();
    const TrackStep pred = predict(so_far, step, o.estimator, o.bspline_window);
    const TrackStep& last = so_far.back();
    // The region: a short stretch either way of the prediction (for a tube half a step: a
    // straight instance on a bent tube sits off its centerline by about a third of the sagitta,
    // (length / 2)^2 / 2 rho). The data ends where it holds few points, or most of them behind
    // the predicted center; before stopping, regions three and six times as long are tried, to
    // bridge a gap in the data. (Not enough for a stretch of two radii with 80% of the points
    // missing: that still ends a track; see the README's notes.)
    auto data_ends = [&](const std::vector<Vec3>& pts, double widen) {
      std::size_t ahead = 0;
      for (const Vec3& p : pts) ahead += (p - pred.center).dot(pred.axis) > 0;
      return pts.size() < std::max<std::size_t>(20, first_points / 4) || ahead < 0.3 * static_cast<double>(pts.size()) ||
             (model.type == TemplateType::ridge && model.core_ahead(pts, pred) < 0.5 * widen * static_cast<double>(first_core));
    };
    std::vector<Vec3> pts;
    bool ends = true;
    for (double widen : {1.0, 3.0, 6.0}) {
      pts = model.region(pred, widen * model.half_length_per_step * step);
      if (!(ends = data_ends(pts, widen))) break;
    }
    if (ends) {
      out.stopped_because = TrackStop::left_region;
      return out;
    }
    TrackStep s = model.fit(pts, pred, c, o.warm_start ? &warm : nullptr);
    if (s.axis.dot(last.axis) < 0) s.axis = -s.axis;
    s.points = pts.size();
    s.prediction_error = (s.center - pred.center).norm();
    s.objective = model.objective(pts, s, noise);
    s.time_s = seconds_since(t0);
    const double width = s.width();
    // the gate, and a fit that is not the predicted instance: a width far from the start's, a
    // center that moved across the path by more than a width, or no advance the way the
    // estimator predicted (the last fitted axis can swing where a tube branches)
    if (!(s.objective <= gate) || !(width < 3 * width0) || !(width > width0 / 3) || !(s.prediction_error < width) ||
        (s.center - last.center).dot(pred.axis) < 0.25 * step) {
      out.stopped_because = TrackStop::gate;
      return out;
    }
    // closed: back at the start, heading the way the track began; or, on the way back, onto the
    // steps of the way ahead (the loop closed between their ends)
    const double near = std::max(0.75 * step, 0.5 * width);
    bool meets = false;
    if (so_far.size() >= 3)
      for (const TrackStep& f : other) // (not the way ahead's first steps, next to the start)
        meets = meets || ((f.center - first.center).norm() > 2 * near && (s.center - f.center).norm() < near && std::abs(s.axis.dot(f.axis)) > 0.5);
    if ((so_far.size() >= 6 && (s.center - first.center).norm() < near && s.axis.dot(so_far.front().axis) > 0.5) || meets) {
      out.stopped_because = TrackStop::closed_loop;
      out.closed = true;
      return out;
    }
    so_far.push_back(s);
    out.steps.push_back(s);
    ++counter;
    if (o.progress) o.progress(s, counter);
  }
  out.stopped_because = TrackStop::max_steps;
  return out;
}

// The point spacing: the median distance to the nearest other point at another position, over a
// sample (duplicated points, as in an unwelded mesh, do not make it zero).
double point_spacing(const PointSetDistance& data) {
  std::vector<double> nn;
  const std::size_t stride = std::max<std::size_t>(1, data.size() / 500);
  for (std::size_t i = 0; i < data.size(); i += stride) {
    for (std::size_t j : data.nearest(data.point(i), 8)) {
      const double d = (data.point(j) - data.point(i)).norm();
      if (d > 0) {
        nn.push_back(d);
        break;
      }
    }
  }
  return std::max(median(nn), 1e-12);
}

void check_start(const PointSetDistance& data, const Vec3& start, double spacing, const char* what, const std::string& source) {
  if (!start.allFinite()) throw InvalidArgument("the start point must be finite");
  const double off = data.closest(start).distance;
  // (a start on a tube's axis lies a radius from its wall: the start fit grows balls to 200 spacings)
  if (off > 150 * spacing) {
    char text[200];
    std::snprintf(text, sizeof text, "the start point lies %.4g from the nearest data point (over 150 point spacings): not %s", off, what);
    throw InvalidInput(source, text);
  }
}

// Algorithm 2 from a first instance: the noise and the step from it, then both ways (or the
// given direction) until each end.
Track track(const InstanceModel& model, TrackStep first, const Vec3& start, double spacing, const TrackOptions& o,
            Clock::time_point t0) {
  Track track;
  track.type = model.type;
  const double width0 = first.width();
  track.step = o.step > 0 ? o.step : 0.8 * width0;
  // noise: the MAD of the distances across the start, refitting with the scale it gives, twice
  const std::vector<Vec3> region = model.region(first, model.half_length_per_step * track.step);
  double noise = 0.1 * spacing, c = 0.1 * width0;
  for (int pass = 0; pass < 2 && region.size() >= 20; ++pass) {
    first = model.fit(region, first, c);
    std::vector<double> d = model.distances(region, first);
    const double m = median(d);
    for (double& x : d) x = std::abs(x - m);
    noise = std::max(1.4826 * median(d), 0.1 * spacing);
    c = std::max(3 * noise, 0.02 * width0);
  }
  // the first instance sits across the start
  first.center += (start - first.center).dot(first.axis) * first.axis;
  first.instance = moved(*first.instance, pose_along(first.center, first.axis, first.normal()));
  first.index = 0;
  first.iterations = 0;
  first.points = region.size();
  track.noise = noise;
  track.gate = o.gate > 0 ? o.gate : 2.5 * noise;
  first.objective = model.objective(region, first, noise);
  first.time_s = seconds_since(t0);
  int counter = 1;
  if (o.progress) o.progress(first, counter);

  // ahead: the given direction's side, else the side where the axis's largest component is
  // positive (the fitted axis's sign is arbitrary: a rounding decided it, and a closed loop
  // went round the other way at another scale of the data)
  Vec3 ahead = first.axis;
  Eigen::Index largest = 0;
  ahead.cwiseAbs().maxCoeff(&largest);
  if (ahead[largest] < 0) ahead = -ahead;
  if (o.direction && o.direction->norm() > 0 && o.direction->dot(ahead) < 0) ahead = -ahead;
  first.axis = ahead;
  first.instance = moved(*first.instance, pose_along(first.center, ahead, first.normal()));
  const Direction1 forward = track_one_way(model, first, ahead, track.step, noise, track.gate, o, counter);
  Direction1 backward;
  if (!o.direction && !forward.closed) {
    TrackStep back = first;
    back.axis = -ahead;
    back.instance = moved(*first.instance, pose_along(first.center, -ahead, first.normal()));
    backward = track_one_way(model, back, -ahead, track.step, noise, track.gate, o, counter, forward.steps);
  }
  for (auto it = backward.steps.rbegin(); it != backward.steps.rend(); ++it) {
    TrackStep s = *it;
    s.axis = -s.axis;
    s.instance = moved(*s.instance, pose_along(s.center, s.axis, s.normal()));
    track.steps.push_back(s);
  }
  track.steps.push_back(first);
  for (const TrackStep& s : forward.steps) track.steps.push_back(s);
  for (std::size_t i = 0; i < track.steps.size(); ++i) track.steps[i].index = static_cast<int>(i);
  track.closed = forward.closed || backward.closed;
  track.stopped_because = forward.stopped_because;
  track.stopped_back = backward.stopped_because;
  for (std::size_t i = 1; i < track.steps.size(); ++i) track.length += (track.steps[i].center - track.steps[i - 1].center).norm();
  if (track.closed && track.steps.size() > 1) track.length += (track.steps.front().center - track.steps.back().center).norm();
  track.time_s = seconds_since(t0);
  return track;
}

} // namespace

double TrackStep::value(const std::string& name) const {
  if (!instance) throw InvalidArgument("a track step without its instance has no '" + name + "'");
  const std::vector<std::string> names = instance->parameter_names();
  const Eigen::VectorXd q = instance->parameters();
  for (std::size_t i = 6; i < names.size(); ++i)
    if (names[i] == name) return q[static_cast<Eigen::Index>(i)];
  throw InvalidArgument("a " + instance->name() + " has no parameter '" + name + "'");
}

double TrackStep::width() const {
  if (!instance) return 0;
  const std::vector<ParameterSpec>& specs = instance->kind().intrinsics();
  const Eigen::VectorXd q = instance->parameters();
  for (std::size_t i = 0; i < specs.size(); ++i)
    if (specs[i].role == ParameterRole::extent) return q[6 + static_cast<Eigen::Index>(i)];
  return 0;
}

Track transformed(const Track& track, const Mat3& R, const Vec3& o, double s) {
  Track out = track;
  for (TrackStep& step : out.steps) {
    step.center = o + s * R * step.center;
    step.axis = R * step.axis;
    if (step.instance) step.instance = std::shared_ptr<FeatureTemplate>(transformed(*step.instance, R, o, s));
    step.objective *= s, step.prediction_error *= s;
  }
  out.noise *= s, out.step *= s, out.gate *= s, out.length *= s;
  return out;
}

std::string to_string(TrackStop stop) {
  switch (stop) {
  case TrackStop::none: return "";
  case TrackStop::gate: return "gate";
  case TrackStop::left_region: return "left_region";
  case TrackStop::max_steps: return "max_steps";
  case TrackStop::closed_loop: return "closed_loop";
  }
  return "";
}

std::string to_string(Estimator e) { return e == Estimator::linear ? "linear" : "bspline"; }

Estimator estimator_from_string(const std::string& name) {
  if (name == "linear") return Estimator::linear;
  if (name == "bspline") return Estimator::bspline;
  throw InvalidArgument("unknown estimator '" + name + "' (linear or bspline)");
}

Track track_tube(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < 30) throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a tube needs at least 30");
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, "on or inside a tube", source);
  TrackStep first = fit_start(data, start, spacing, 1.0, source);
  // the instance's length is the step (TEMPLATES.md's segment length)
  auto tube = std::make_shared<TubeTemplate>(static_cast<const TubeTemplate&>(*first.instance));
  tube->length = o.step > 0 ? o.step : 0.8 * first.width();
  first.instance = tube;
  return track({data, TemplateType::tube, 0.5}, first, start, spacing, o, t0);
}

Track track_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < 60) throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a ridge needs at least 60");
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, "on or near a ridge", source);
  require_engine(o.engine);
  TrackStep first = fit_ridge_start(data, start, spacing, 1.0, o.engine, source);
  // the strip is a step long (TEMPLATES.md's segment length)
  auto ridge = std::make_shared<RidgeTemplate>(static_cast<const RidgeTemplate&>(*first.instance));
  ridge->patch.length_x = o.step > 0 ? o.step : 0.8 * first.width();
  first.instance = ridge;
  return track({data, TemplateType::ridge, 1.0}, first, start, spacing, o, t0);
}

} // namespace ffit
