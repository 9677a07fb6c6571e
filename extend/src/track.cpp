// Algorithm 2 for tubes: a chain of cylinder instances, each fitted by BFGS on the data near
// its predicted pose.
#include "ffit/extend/track.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>

#include "ffit/extend/bspline.h"
#include "ffit/fitting/bfgs.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"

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

struct CylinderFit {
  Cylinder cylinder;
  double loss = 0; // mean Welsch loss, in units of c/2 (0 perfect, 1 every point far)
  int iterations = 0;
};

// Fits a cylinder to points from `start` with Welsch's loss of scale `c`, over 5 parameters:
// the center's offsets across the axis (it does not slide along it), the axis's tilt and the
// log of the radius.
CylinderFit fit_cylinder(const std::vector<Vec3>& pts, const Cylinder& start, double c) {
  const Vec3 u0 = start.axis.normalized();
  const Vec3 e1 = any_perpendicular(u0), e2 = u0.cross(e1);
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 5, 1>>;
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const AD x0(x[0], 5, 0), x1(x[1], 5, 1), x2(x[2], 5, 2), x3(x[3], 5, 3), x4(x[4], 5, 4);
    Eigen::Matrix<AD, 3, 1> o, u;
    for (int k = 0; k < 3; ++k) {
      o[k] = AD(start.center[k]) + x0 * e1[k] + x1 * e2[k];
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
  const BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(5), bo);
  CylinderFit out;
  out.cylinder.center = start.center + r.x[0] * e1 + r.x[1] * e2;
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
// done when the ball is about twice the radius it finds.
struct StartFit {
  Cylinder cylinder;
  double noise = 0;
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
  if (!found) throw InvalidInput(source, "no tube fits the data near the start point (fewer than 30 points around it)");
  // noise: the MAD of the wall distances across the start (a short segment, so that the bend
  // of the tube does not count as noise), refitting with the scale it gives, twice
  const std::vector<Vec3> pts = local_region(data, best.cylinder, 0.4 * best.cylinder.radius, 1.8 * best.cylinder.radius);
  best.noise = 0.1 * spacing;
  double c = 0.1 * best.cylinder.radius;
  for (int pass = 0; pass < 2 && pts.size() >= 20; ++pass) {
    best.cylinder = fit_cylinder(pts, best.cylinder, c).cylinder;
    std::vector<double> d = wall_distances(pts, best.cylinder);
    const double m = median(d);
    for (double& x : d) x = std::abs(x - m);
    best.noise = std::max(1.4826 * median(d), 0.1 * spacing);
    c = std::max(3 * best.noise, 0.02 * best.cylinder.radius);
  }
  return best;
}

double region_half_length(double step) { return 0.5 * step; }

struct Direction1 {
  std::vector<TrackStep> steps; // after the start, in tracking order
  std::string stopped_because;
  bool closed = false;
};

// Predicts the next instance from the track so far (centers in order, the last one current).
Cylinder predict(const std::vector<TrackStep>& so_far, double step, Estimator estimator, int window) {
  const TrackStep& last = so_far.back();
  Cylinder c;
  c.radius = last.radius;
  if (estimator == Estimator::linear || static_cast<int>(so_far.size()) < 4) {
    c.center = last.center + step * last.axis;
    c.axis = last.axis;
    return c;
  }
  const std::size_t n = std::min<std::size_t>(so_far.size(), static_cast<std::size_t>(std::max(window, 4)));
  Eigen::MatrixXd P(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) P.col(static_cast<Eigen::Index>(i)) = so_far[so_far.size() - n + i].center;
  const BSplineCurve spline(P, 3);
  const double chord = spline.length(0, 1);
  const double du = step / std::max(chord, 1e-300);
  // tangent and curvature at the end (second derivative by a difference of first ones), the
  // path continued along the osculating circle to second order
  const Vec3 d1 = spline.derivative(1.0), d0 = spline.derivative(1.0 - du);
  const double speed = d1.norm();
  const Vec3 t = d1 / speed;
  Vec3 k = ((d1 - d0) / du - ((d1 - d0) / du).dot(t) * t) / (speed * speed); // curvature vector
  if (k.norm() * step > 0.5) k *= 0.5 / (k.norm() * step);                     // no more than a 30-degree turn
  c.center = last.center + step * t + 0.5 * step * step * k;
  c.axis = (t + step * k).normalized();
  return c;
}

Direction1 track_one_way(const PointSetDistance& data, const TrackStep& first, const Vec3& travel, double step, double noise,
                         double gate, const TrackOptions& o, int& counter) {
  Direction1 out;
  std::vector<TrackStep> so_far{first};
  so_far.back().axis = travel.normalized();
  const double c_loss_floor = 0.02 * first.radius;
  std::size_t first_points = first.points;
  for (int k = 0; k < o.max_steps; ++k) {
    const auto t0 = Clock::now();
    Cylinder pred = predict(so_far, step, o.estimator, o.bspline_window);
    const TrackStep& last = so_far.back();
    // The region: half a step either way of the prediction (a straight instance on a bent
    // tube sits off its centerline by about a third of the sagitta, (length / 2)^2 / 2 rho),
    // within 1.6 radii of its axis. The data ends where it holds few points, or most of them
    // behind the predicted center; before stopping, regions three and six times as long are
    // tried, to bridge a gap in the data. (Not enough for a stretch of two radii with 80% of the
    // points missing: that still ends a track; see the README's notes.)
    auto data_ends = [&](const std::vector<Vec3>& pts) {
      std::size_t ahead = 0;
      for (const Vec3& p : pts) ahead += (p - pred.center).dot(pred.axis) > 0;
      return pts.size() < std::max<std::size_t>(20, first_points / 4) || ahead < 0.3 * static_cast<double>(pts.size());
    };
    std::vector<Vec3> pts;
    bool ends = true;
    for (double widen : {1.0, 3.0, 6.0}) {
      pts = local_region(data, pred, widen * region_half_length(step), 1.6 * last.radius);
      if (!(ends = data_ends(pts))) break;
    }
    if (ends) {
      out.stopped_because = "left_region";
      return out;
    }
    const CylinderFit fit = fit_cylinder(pts, pred, std::max(3 * noise, c_loss_floor));
    TrackStep s;
    s.center = fit.cylinder.center;
    s.axis = fit.cylinder.axis.dot(last.axis) >= 0 ? fit.cylinder.axis : Vec3(-fit.cylinder.axis);
    s.radius = fit.cylinder.radius;
    s.iterations = fit.iterations;
    s.points = pts.size();
    double sum = 0;
    for (double d : wall_distances(pts, fit.cylinder)) sum += std::min(std::abs(d), 3 * noise);
    s.objective = sum / static_cast<double>(pts.size());
    s.time_s = seconds_since(t0);
    if (!(s.objective <= gate) || !(s.radius < 3 * first.radius) || !(s.radius > first.radius / 3) ||
        (s.center - last.center).dot(last.axis) < 0.25 * step) {
      out.stopped_because = "gate";
      return out;
    }
    // closed: back at the start, heading the way the track began
    if (so_far.size() >= 6 && (s.center - first.center).norm() < 0.75 * step && s.axis.dot(so_far.front().axis) > 0.5) {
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
  // the point spacing: the median distance to the nearest other point, over a sample
  std::vector<double> nn;
  const std::size_t stride = std::max<std::size_t>(1, data.size() / 500);
  for (std::size_t i = 0; i < data.size(); i += stride) {
    const std::vector<std::size_t> k = data.nearest(data.point(i), 2);
    if (k.size() == 2) nn.push_back((data.point(k[1]) - data.point(i)).norm());
  }
  const double spacing = std::max(median(nn), 1e-12);
  if (!start.allFinite()) throw InvalidArgument("the start point must be finite");
  const double off = data.closest(start).distance;
  if (off > 50 * spacing) {
    char text[200];
    std::snprintf(text, sizeof text, "the start point lies %.4g from the nearest data point (over 50 point spacings): not on or inside a tube", off);
    throw InvalidInput(source, text);
  }
  const StartFit sf = fit_start(data, start, spacing, source);
  Track track;
  track.noise = sf.noise;
  track.step = o.step > 0 ? o.step : 0.8 * sf.cylinder.radius;
  track.gate = o.gate > 0 ? o.gate : 2.5 * sf.noise;
  // the first instance sits across the start: its center on the axis nearest the start
  TrackStep first;
  first.center = sf.cylinder.center + (start - sf.cylinder.center).dot(sf.cylinder.axis) * sf.cylinder.axis;
  first.axis = sf.cylinder.axis;
  first.radius = sf.cylinder.radius;
  const std::vector<Vec3> region =
      local_region(data, {first.center, first.axis, first.radius}, region_half_length(track.step), 1.6 * first.radius);
  first.points = region.size();
  double sum = 0;
  for (double d : wall_distances(region, {first.center, first.axis, first.radius})) sum += std::min(std::abs(d), 3 * sf.noise);
  first.objective = region.empty() ? 0 : sum / static_cast<double>(region.size());
  first.time_s = seconds_since(t0);
  int counter = 1;
  if (o.progress) o.progress(first, counter);

  Vec3 ahead = first.axis;
  if (o.direction && o.direction->norm() > 0 && o.direction->dot(ahead) < 0) ahead = -ahead;
  first.axis = ahead;
  const Direction1 forward = track_one_way(data, first, ahead, track.step, sf.noise, track.gate, o, counter);
  Direction1 backward;
  if (!o.direction && !forward.closed) {
    TrackStep back = first;
    back.axis = -ahead;
    backward = track_one_way(data, back, -ahead, track.step, sf.noise, track.gate, o, counter);
  }
  for (auto it = backward.steps.rbegin(); it != backward.steps.rend(); ++it) {
    TrackStep s = *it;
    s.axis = -s.axis;
    track.steps.push_back(s);
  }
  track.steps.push_back(first);
  for (const TrackStep& s : forward.steps) track.steps.push_back(s);
  for (std::size_t i = 0; i < track.steps.size(); ++i) track.steps[i].index = static_cast<int>(i);
  track.closed = forward.closed;
  track.stopped_because = forward.stopped_because;
  track.stopped_back = backward.stopped_because;
  for (std::size_t i = 1; i < track.steps.size(); ++i) track.length += (track.steps[i].center - track.steps[i - 1].center).norm();
  if (track.closed && track.steps.size() > 1) track.length += (track.steps.front().center - track.steps.back().center).norm();
  track.time_s = seconds_since(t0);
  return track;
}

} // namespace ffit
