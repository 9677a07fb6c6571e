// Algorithm 2 for tubes and ridges: a chain of instances, each fitted by BFGS on the data near
// its predicted pose. One driver (`track`) runs both; an `InstanceModel` holds what differs.
#include "ffit/extend/track.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/bfgs.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace {

using Clock = std::chrono::steady_clock;

struct Cylinder {
  Vec3 center = Vec3::Zero();
  Vec3 axis = Vec3::UnitX();
  double radius = 1;
};

// Signed distances of points to a cylinder's wall.
std::vector<double> wall_distances(const std::vector<Vec3>& pts, const Cylinder& c) {
  std::vector<double> d;
  d.reserve(pts.size());
  for (const Vec3& p : pts) d.push_back((p - c.center).cross(c.axis).norm() - c.radius);
  return d;
}

// What one step's fit hands the next: BFGS's final inverse Hessian (the next local problem is
// nearly the same, in the same coordinates) and, for a cylinder, the reference direction of
// its coordinates across the axis, carried along the path so that they mean the same thing.
struct WarmStart {
  Vec3 reference = Vec3::Zero();
  Eigen::MatrixXd inverse_hessian;
};

struct CylinderFit {
  Cylinder cylinder;
  double loss = 0; // mean Welsch loss, in units of c/2 (0 perfect, 1 every point far)
  int iterations = 0;
};

// Fits a cylinder to points from `start` with Welsch's loss of scale `c`, over 5 parameters:
// the center's offsets across the axis (it does not slide along it) in units of the start's
// radius, the axis's tilt and the log of the radius (all of them of the size 1 at any scale of the
// data, as BFGS's tolerances expect). `warm` (optional) is read and updated.
CylinderFit fit_cylinder(const std::vector<Vec3>& pts, const Cylinder& start, double c, WarmStart* warm = nullptr) {
  const Vec3 u0 = start.axis.normalized();
  Vec3 e1 = any_perpendicular(u0);
  if (warm && warm->reference.squaredNorm() > 0) {
    const Vec3 carried = warm->reference - warm->reference.dot(u0) * u0;
    if (carried.norm() > 0.1) e1 = carried.normalized();
  }
  const Vec3 e2 = u0.cross(e1);
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 5, 1>>;
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const AD x0(x[0], 5, 0), x1(x[1], 5, 1), x2(x[2], 5, 2), x3(x[3], 5, 3), x4(x[4], 5, 4);
    Eigen::Matrix<AD, 3, 1> o, u;
    for (int k = 0; k < 3; ++k) {
      o[k] = AD(start.center[k]) + start.radius * (x0 * e1[k] + x1 * e2[k]);
      u[k] = AD(u0[k]) + x2 * e1[k] + x3 * e2[k];
    }
    const AD un = sqrt(u.squaredNorm());
    for (int k = 0; k < 3; ++k) u[k] = u[k] / un;
    const AD r = start.radius * exp(x4);
    AD sum(0.0);
    for (const Vec3& p : pts) {
      Eigen::Matrix<AD, 3, 1> d;
      for (int k = 0; k < 3; ++k) d[k] = AD(p[k]) - o[k];
      const AD along = d.dot(u);
      const AD radial2 = d.squaredNorm() - along * along;
      const AD dist = sqrt(radial2 + 1e-300) - r;
      const AD loss = 1.0 - exp(-(dist * dist) / (c * c));
      sum += loss;
    }
    const double n = static_cast<double>(std::max<std::size_t>(pts.size(), 1));
    g = sum.derivatives() / n;
    return sum.value() / n;
  };
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-9;
  bo.f_tolerance = 1e-12;
  if (warm && warm->inverse_hessian.rows() == 5) bo.inverse_hessian = warm->inverse_hessian;
  const BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(5), bo);
  if (warm) *warm = {e1, r.inverse_hessian};
  CylinderFit out;
  out.cylinder.center = start.center + start.radius * (r.x[0] * e1 + r.x[1] * e2);
  out.cylinder.axis = (u0 + r.x[2] * e1 + r.x[3] * e2).normalized();
  out.cylinder.radius = start.radius * std::exp(r.x[4]);
  out.loss = r.f;
  out.iterations = r.iterations;
  return out;
}

// A circle through points projected across an axis (Kasa's algebraic fit): a start for
// `fit_cylinder` from any patch of the wall.
Cylinder circle_start(const std::vector<Vec3>& pts, const Vec3& axis, const Vec3& origin) {
  const Vec3 u = axis.normalized(), e1 = any_perpendicular(u), e2 = u.cross(e1);
  Eigen::MatrixXd A(static_cast<Eigen::Index>(pts.size()), 3);
  Eigen::VectorXd b(static_cast<Eigen::Index>(pts.size()));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const double x = (pts[i] - origin).dot(e1), y = (pts[i] - origin).dot(e2);
    A.row(static_cast<Eigen::Index>(i)) << x, y, 1;
    b[static_cast<Eigen::Index>(i)] = -(x * x + y * y);
  }
  const Eigen::Vector3d s = A.colPivHouseholderQr().solve(b);
  Cylinder c;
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

// The points near a cylinder segment: within `half_length` along the axis of `center` and
// within `reach` of the axis.
std::vector<Vec3> local_region(const PointSetDistance& data, const Cylinder& c, double half_length, double reach) {
  std::vector<Vec3> out;
  for (std::size_t i : data.within(c.center, std::hypot(half_length, reach))) {
    const Vec3 d = data.point(i) - c.center;
    const double along = d.dot(c.axis);
    if (std::abs(along) <= half_length && (d - along * c.axis).norm() <= reach) out.push_back(data.point(i));
  }
  return out;
}

// The instance at the start: balls of growing size around the start, a cylinder from each of
// the three principal directions of the points in it (and Kasa's circle across), the best kept;
// done when the ball is 1.5 times the radius it finds.
struct StartFit {
  Cylinder cylinder;
};

StartFit fit_start(const PointSetDistance& data, const Vec3& start, double spacing, const std::string& source) {
  StartFit best;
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
    CylinderFit fit;
    fit.loss = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const Cylinder c0 = circle_start(pts, es.eigenvectors().col(k), m);
      if (!(c0.radius > 0.5 * spacing) || !(c0.radius < 4 * R)) continue;
      const CylinderFit f = fit_cylinder(pts, c0, 0.2 * c0.radius);
      if (f.loss < fit.loss) fit = f;
    }
    if (!std::isfinite(fit.loss)) continue;
    found = true;
    best.cylinder = fit.cylinder;
    // the center on the axis across the start (it is free to slide along the axis)
    best.cylinder.center += (start - best.cylinder.center).dot(best.cylinder.axis) * best.cylinder.axis;
    if (R >= 1.5 * fit.cylinder.radius && pts.size() >= 150) break;
  }
  if (!found) throw InvalidInput(source, "no tube fits the data near the start point");
  return best;
}

// ---- ridges ------------------------------------------------------------------------------------

// Points near a ridge instance: within `half_length` of its center along its axis, `reach` across
// it, and a band about the ridge's height along its normal.
std::vector<Vec3> ridge_region(const PointSetDistance& data, const TrackStep& s, double half_length) {
  const Pose pose = Pose::from_axes(s.center, s.normal, s.axis);
  const double reach = 2.0 * s.half_width;
  const double lo = std::min(0.0, s.height) - 0.75 * s.half_width, hi = std::max(0.0, s.height) + 0.75 * s.half_width;
  std::vector<Vec3> out;
  for (std::size_t i : data.within(s.center, std::sqrt(half_length * half_length + reach * reach + std::max(lo * lo, hi * hi)))) {
    const Vec3 l = pose.to_local(data.point(i));
    if (std::abs(l.x()) <= half_length && std::abs(l.y()) <= reach && l.z() >= lo && l.z() <= hi) out.push_back(data.point(i));
  }
  return out;
}

// The ridge template of an instance, in the data's frame (its patch does not enter the distances).
RidgeTemplate ridge_of(const TrackStep& s) {
  RidgeParams p;
  p.pose = Pose::from_axes(s.center, s.normal, s.axis);
  p.height = s.height;
  p.half_width = s.half_width;
  return RidgeTemplate(p, Patch{});
}

std::vector<double> ridge_distances(const std::vector<Vec3>& pts, const TrackStep& s) {
  Eigen::VectorXd d;
  ridge_of(s).surface_distances(pts, d, nullptr);
  return {d.data(), d.data() + d.size()};
}

// Refits a ridge instance to points with Welsch's loss of scale `c` over 7 parameters, in the
// frame of `start`: the origin's offsets across the ridge and along its normal (it does not slide
// along the crest), a small rotation, the height and the log of the half-width, lengths in units
// of the start's half-width (of the size 1 at any scale of the data). `warm` (optional) is read
// and updated.
TrackStep fit_ridge(const std::vector<Vec3>& world, const TrackStep& start, double c, WarmStart* warm = nullptr) {
  const Pose frame = Pose::from_axes(start.center, start.normal, start.axis);
  std::vector<Vec3> pts;
  pts.reserve(world.size());
  for (const Vec3& p : world) pts.push_back(frame.to_local(p));
  RidgeTemplate local(RidgeParams{Pose{}, start.height, start.half_width}, Patch{});
  const auto q_of = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd q(8);
    const double w = start.half_width;
    q << 0, w * x[0], w * x[1], x[2], x[3], x[4], start.height + w * x[5], w * std::exp(x[6]);
    return q;
  };
  const double n = static_cast<double>(std::max<std::size_t>(pts.size(), 1));
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const Eigen::VectorXd q = q_of(x);
    local.set_parameters(q);
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    local.surface_distances(pts, d, &J);
    const Eigen::ArrayXd e = (-(d.array() / c).square()).exp();
    // d loss / d q for loss = 1 - exp(-d^2 / c^2)
    const Eigen::VectorXd gq = J.transpose() * (2 / (c * c) * d.array() * e).matrix();
    g.resize(7);
    const double w = start.half_width;
    g << w * gq[1], w * gq[2], gq[3], gq[4], gq[5], w * gq[6], gq[7] * q[7];
    g /= n;
    return (1 - e).sum() / n;
  };
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-9;
  bo.f_tolerance = 1e-12;
  if (warm && warm->inverse_hessian.rows() == 7) bo.inverse_hessian = warm->inverse_hessian;
  const BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(7), bo);
  if (warm) warm->inverse_hessian = r.inverse_hessian;
  local.set_parameters(q_of(r.x));
  TrackStep out = start;
  const Pose& lp = local.params.pose;
  out.center = frame.to_world(lp.center);
  const Mat3 R = frame.matrix() * lp.matrix();
  out.axis = R.col(0);
  out.normal = R.col(2);
  out.height = local.params.height;
  out.half_width = local.params.half_width;
  out.iterations = r.iterations;
  return out;
}

// The first ridge instance: Algorithm 1's ridge-versus-plane test on balls of growing size
// around the start, until the ball holds the ridge's whole foot with flat ground either side
// (radius at least 2.5 half-widths).
TrackStep fit_ridge_start(const PointSetDistance& data, const Vec3& start, double spacing, const std::string& source) {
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
      region = prepare_region(g, source);
    } catch (const InvalidInput&) { // a small ball of collinear or identical points: grow it
      continue;
    }
    // a ridge only where it explains the ball clearly better than a plane (Algorithm 1's test)
    RecognizeOptions ro;
    ro.types = {TemplateType::ridge};
    const Recognition rec = recognize(region, ro);
    if (rec.type != "ridge") continue;
    const auto* ridge = dynamic_cast<const RidgeTemplate*>(rec.candidates.front().fitted.get());
    if (ridge == nullptr) continue;
    const RidgeParams& p = ridge->params;
    TrackStep s;
    s.axis = p.pose.axis();
    s.normal = p.pose.normal();
    s.center = p.pose.center + (start - p.pose.center).dot(s.axis) * s.axis; // across the start
    s.height = p.height;
    s.half_width = p.half_width;
    const double noise = region.noise * region.scale;
    // a ridge of the surface inside the ball, the start over its foot and near its surface
    const Vec3 l = p.pose.to_local(start);
    if (!(p.half_width > 2 * spacing) || !(std::abs(p.height) > 4 * noise) || !(p.half_width < R) || !(std::abs(p.height) < R) ||
        !(std::abs(l.y()) < p.half_width) || !(std::abs(ridge_distances({start}, s)[0]) < 0.25 * p.half_width))
      continue;
    found = s;
    if (R >= 2.5 * p.half_width) break;
  }
  if (!found) throw InvalidInput(source, "no ridge fits the data near the start point");
  return *found;
}

// ---- the driver -----------------------------------------------------------------------------------

// What Algorithm 2 needs from a template kind.
struct InstanceModel {
  const PointSetDistance& data;
  TemplateType type;
  double half_length_per_step; // the local region reaches this many steps either way of the center

  std::vector<Vec3> region(const TrackStep& s, double half_length) const {
    if (type == TemplateType::ridge) return ridge_region(data, s, half_length);
    return local_region(data, {s.center, s.axis, s.radius}, half_length, 1.6 * s.radius);
  }
  std::vector<double> distances(const std::vector<Vec3>& pts, const TrackStep& s) const {
    if (type == TemplateType::ridge) return ridge_distances(pts, s);
    return wall_distances(pts, {s.center, s.axis, s.radius});
  }
  // Refits `start` on `pts` with the robust scale c: pose, widths and iterations.
  TrackStep fit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm = nullptr) const {
    if (type == TemplateType::ridge) return fit_ridge(pts, start, c, warm);
    const CylinderFit f = fit_cylinder(pts, {start.center, start.axis, start.radius}, c, warm);
    TrackStep s = start;
    s.center = f.cylinder.center;
    s.axis = f.cylinder.axis;
    s.radius = f.cylinder.radius;
    s.iterations = f.iterations;
    return s;
  }
  // The points of the instance's core ahead of its center: for a ridge those over its foot
  // (|y| < w), which must stay covered as the ridge leaves the data across a border at a slant
  // (a ridge's region keeps most of its points while half its foot is gone); for a tube all.
  std::size_t core_ahead(const std::vector<Vec3>& pts, const TrackStep& s) const {
    std::size_t count = 0;
    const Vec3 across = s.normal.cross(s.axis);
    for (const Vec3& p : pts)
      count += (p - s.center).dot(s.axis) > 0 && (type != TemplateType::ridge || std::abs((p - s.center).dot(across)) < s.half_width);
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
  std::string stopped_because;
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
// center and axis, the widths carried over, a ridge's normal kept square to the new axis.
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
  if (c.normal.squaredNorm() > 0) c.normal = (last.normal - last.normal.dot(c.axis) * c.axis).normalized();
  return c;
}

Direction1 track_one_way(const InstanceModel& model, const TrackStep& first, const Vec3& travel, double step, double noise,
                         double gate, const TrackOptions& o, int& counter, const std::vector<TrackStep>& other = {}) {
  Direction1 out;
  std::vector<TrackStep> so_far{first};
  so_far.back().axis = travel.normalized();
  const double width0 = Track::width(model.type, first);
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
      out.stopped_because = "left_region";
      return out;
    }
    TrackStep s = model.fit(pts, pred, c, o.warm_start ? &warm : nullptr);
    if (s.axis.dot(last.axis) < 0) s.axis = -s.axis;
    s.points = pts.size();
    s.prediction_error = (s.center - pred.center).norm();
    s.objective = model.objective(pts, s, noise);
    s.time_s = seconds_since(t0);
    const double width = Track::width(model.type, s);
    // the gate, and a fit that is not the predicted instance: a width far from the start's, a
    // center that moved across the path by more than a width, or no advance the way the
    // estimator predicted (the last fitted axis can swing where a tube branches)
    if (!(s.objective <= gate) || !(width < 3 * width0) || !(width > width0 / 3) || !(s.prediction_error < width) ||
        (s.center - last.center).dot(pred.axis) < 0.25 * step) {
      out.stopped_because = "gate";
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
      out.stopped_because = "closed_loop";
      out.closed = true;
      return out;
    }
    so_far.push_back(s);
    out.steps.push_back(s);
    ++counter;
    if (o.progress) o.progress(s, counter);
  }
  out.stopped_because = "max_steps";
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
  const double width0 = Track::width(model.type, first);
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
  const Direction1 forward = track_one_way(model, first, ahead, track.step, noise, track.gate, o, counter);
  Direction1 backward;
  if (!o.direction && !forward.closed) {
    TrackStep back = first;
    back.axis = -ahead;
    backward = track_one_way(model, back, -ahead, track.step, noise, track.gate, o, counter, forward.steps);
  }
  for (auto it = backward.steps.rbegin(); it != backward.steps.rend(); ++it) {
    TrackStep s = *it;
    s.axis = -s.axis;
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
  const StartFit sf = fit_start(data, start, spacing, source);
  TrackStep first;
  first.center = sf.cylinder.center;
  first.axis = sf.cylinder.axis;
  first.radius = sf.cylinder.radius;
  return track({data, TemplateType::tube, 0.5}, first, start, spacing, o, t0);
}

Track track_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < 60) throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a ridge needs at least 60");
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, "on or near a ridge", source);
  const TrackStep first = fit_ridge_start(data, start, spacing, source);
  return track({data, TemplateType::ridge, 1.0}, first, start, spacing, o, t0);
}

} // namespace ffit
