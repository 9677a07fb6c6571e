// Algorithm 2 for tubes and ridges: a chain of instances (TubeTemplate and RidgeTemplate), each
// refitted by BFGS on the data near its predicted pose through the template's own distances. One
// driver (`track`) runs both; an `InstanceModel` holds where each finds its data.
#include "ffit/extend/track.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ffit/distance/sampling.h"
#include "ffit/extend/bspline.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/bfgs.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/tube.h"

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
// What a refit moves besides the pose: every intrinsic, none (held), or the extents by one
// common factor (a tube's section kept in shape, a circle kept round).
enum class Intrinsics { free, held, one_scale };

InstanceFit refit(const std::vector<Vec3>& world, const FeatureTemplate& start, double width, double c,
                  WarmStart* warm = nullptr, Intrinsics mode = Intrinsics::free) {
  const Pose frame = start.pose();
  std::vector<Vec3> pts;
  pts.reserve(world.size());
  for (const Vec3& p : world) pts.push_back(frame.to_local(p));
  const std::shared_ptr<FeatureTemplate> local = moved(start, Pose{});
  const std::vector<ParameterSpec>& specs = start.kind().intrinsics();
  const Eigen::VectorXd q0 = local->parameters();
  const auto K = static_cast<Eigen::Index>(specs.size());
  const Eigen::Index N = 5 + (mode == Intrinsics::free ? K : mode == Intrinsics::one_scale ? 1 : 0);
  const auto role = [&](Eigen::Index k) { return specs[static_cast<std::size_t>(k)].role; };
  // (the parameters past the intrinsics, a curved base's, are held at the start's: a ridge
  // whose start chose a cylinder or a sphere for its base keeps it along the track)
  const auto q_of = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd q = q0;
    q.head(6 + K) << 0, width * x[0], width * x[1], x[2], x[3], x[4], q0.segment(6, K);
    if (mode == Intrinsics::free)
      for (Eigen::Index k = 0; k < K; ++k)
        q[6 + k] = role(k) == ParameterRole::height ? q0[6 + k] + width * x[5 + k] : q0[6 + k] * std::exp(x[5 + k]);
    if (mode == Intrinsics::one_scale)
      for (Eigen::Index k = 0; k < K; ++k)
        if (role(k) == ParameterRole::extent) q[6 + k] = q0[6 + k] * std::exp(x[5]);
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
    g.head<5>() << width * gq[1], width * gq[2], gq[3], gq[4], gq[5];
    if (mode == Intrinsics::free)
      for (Eigen::Index k = 0; k < K; ++k) g[5 + k] = gq[6 + k] * (role(k) == ParameterRole::height ? width : q[6 + k]);
    if (mode == Intrinsics::one_scale) {
      g[5] = 0;
      for (Eigen::Index k = 0; k < K; ++k)
        if (role(k) == ParameterRole::extent) g[5] += gq[6 + k] * q[6 + k];
    }
    g /= n;
    return (1 - e).sum() / n;
  };
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-9;
  bo.f_tolerance = 1e-12;
  if (warm && warm->inverse_hessian.rows() == N) bo.inverse_hessian = warm->inverse_hessian;
  BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(N), bo);
  // a fit that ran off to no number (an extent over- or underflowing) is no fit: the start, at
  // no better than every point far
  if (!r.x.allFinite() || !q_of(r.x).allFinite() || !std::isfinite(r.f)) r.x.setZero(N), r.f = 1;
  if (warm) warm->inverse_hessian = r.inverse_hessian.allFinite() ? r.inverse_hessian : Eigen::MatrixXd();
  local->set_parameters(q_of(r.x));
  InstanceFit out;
  out.instance = std::shared_ptr<FeatureTemplate>(transformed(*local, frame.matrix(), frame.center, 1.0));
  if (Patch* patch = out.instance->base_patch()) *patch = *start.base_patch();
  out.loss = r.f;
  out.iterations = r.iterations;
  return out;
}

// The step from an instance: the one given, else 0.8 of its local radius (docs/templates.md).
double step_for(const TrackOptions& o, const TrackStep& s) { return o.step > 0 ? o.step : 0.8 * s.local_radius(); }

// A copy of an instance a step long: a tube's segment, a ridge's strip.
std::shared_ptr<FeatureTemplate> with_length(const FeatureTemplate& t, double step) {
  std::shared_ptr<FeatureTemplate> out = t.clone();
  if (auto* tube = dynamic_cast<TubeTemplate*>(out.get()))
    tube->length = step;
  else if (Patch* patch = out->base_patch())
    patch->length_x = step;
  return out;
}

// A tube instance: a cylinder segment of the step's length.
std::shared_ptr<FeatureTemplate> tube_instance(const Vec3& center, const Vec3& axis, double radius, double length) {
  return std::make_shared<TubeTemplate>(TubeParams{pose_along(center, axis, any_perpendicular(axis)), radius}, length);
}

bool kind_turns_freely(const FeatureTemplate& t) { return t.kind().turns_freely(t); }

// The thresholds a tube's track decides by (docs/how-it-works.md, "Tracking thresholds"). Each
// is a property of the geometry, not of a scan, so none is an option.

// The most elongated tube section fitted (radius_u / radius_v): beyond it an ellipse through a
// step's points is two walls side by side (a crossing, a junction) more often than one tube's.
constexpr double kMaxAspect = 4;
// The least elongated one fitted as an ellipse: below it the circle explains the points as well.
constexpr double kMinEllipseAspect = 1.02;
// The sectors of a tube's section a track counts its points in.
constexpr int kSectors = 12;
// Sectors a step's points must fill for its elliptic section's semi-axes and turn to be refitted:
// with two neighbouring sectors missing an ellipse's turn is still determined, with more it is not
// (a patch of the wall missing), and the section is carried as predicted.
constexpr int kSectionSectors = 10;
// Sectors an elliptic section's start must see (9: the ellipse through the points is then closed
// on three sides at least).
constexpr int kEllipseStartSectors = 9;
// Sectors a tube's start must be seen in: under 5 twelfths of the way round, a cylinder is no
// better fitted than a plane by a strip of wall (a plate, a box's side).
constexpr int kStartSectors = 5;
// The share of the points about a tube's start (within 1.5 radii of its center) that must lie on
// its wall (within a fifth of a radius): a tube's are nearly all, a sphere's middle's about two
// thirds (tests/test_phantoms.cpp).
constexpr double kStartWallShare = 0.75;
// A section whose semi-axis changed by more than this log ratio (35%) from the one two local radii
// back is not the tube's: at a crossing an ellipse takes in the other branch's wall a step at a
// time, far faster than a tube's own section changes over two radii.
constexpr double kSectionChange = 0.3;
// How many standard errors of their difference apart a section's semi-axes must be for it to be
// an ellipse (4: a round section's, if their standard error holds, about once in 30,000 steps).
constexpr double kMeasuredApart = 4;

// Which of the kSectors sectors about a tube's axis a point (in the instance's frame) lies in.
std::size_t sector_of(const Vec3& local) {
  const double th = std::atan2(local.z(), local.y());
  return static_cast<std::size_t>(std::clamp(static_cast<int>((th + M_PI) / (2 * M_PI) * kSectors), 0, kSectors - 1));
}

// How much of a tube instance's section its points show: of the sectors about its axis, those
// holding points within a third of its mean radius of its wall and `half` of its center along
// its axis (by default its segment).
int sectors_seen(const std::vector<Vec3>& world, const TubeTemplate& tube, double half = 0) {
  if (!(half > 0)) half = 0.5 * tube.length;
  std::array<int, kSectors> sectors{};
  Eigen::VectorXd d;
  tube.surface_distances(world, d, nullptr);
  const TubeParams& p = tube.params;
  for (std::size_t i = 0; i < world.size(); ++i) {
    const Vec3 l = p.pose.to_local(world[i]);
    if (!(std::abs(d[static_cast<Eigen::Index>(i)]) < p.radius() / 3) || std::abs(l.x()) > half) continue;
    ++sectors[sector_of(l)];
  }
  // (a sector counts with a quarter of the mean count: a stray or two does not fill one)
  const double least = std::max(2.0, 0.25 * std::accumulate(sectors.begin(), sectors.end(), 0) / double(kSectors));
  return static_cast<int>(std::count_if(sectors.begin(), sectors.end(), [&](int k) { return k >= least; }));
}

// The ellipse through 2-D points by Fitzgibbon, Pilu and Fisher's direct least squares (1999),
// in Halir and Flusser's numerically stable form (1998): the conic `A x^2 + B xy + C y^2 + D x +
// E y + F = 0` nearest the points algebraically under `4AC - B^2 = 1`, which makes it an ellipse
// whatever the points. Coordinates are centred and scaled first. None when the points do not
// determine one.
struct Ellipse2 {
  Eigen::Vector2d center;
  double major = 0, minor = 0; // semi-axes
  Eigen::Vector2d major_axis;  // unit
};
std::optional<Ellipse2> fit_ellipse(const std::vector<Eigen::Vector2d>& pts) {
  if (pts.size() < 6) return std::nullopt;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (const auto& p : pts) m += p;
  m /= static_cast<double>(pts.size());
  double scale = 0;
  for (const auto& p : pts) scale += (p - m).norm();
  scale /= static_cast<double>(pts.size());
  if (!(scale > 0)) return std::nullopt;
  const auto n = static_cast<Eigen::Index>(pts.size());
  Eigen::MatrixXd D1(n, 3), D2(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector2d q = (pts[static_cast<std::size_t>(i)] - m) / scale;
    D1.row(i) << q.x() * q.x(), q.x() * q.y(), q.y() * q.y();
    D2.row(i) << q.x(), q.y(), 1;
  }
  const Eigen::Matrix3d S1 = D1.transpose() * D1, S2 = D1.transpose() * D2, S3 = D2.transpose() * D2;
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(S3);
  if (!lu.isInvertible()) return std::nullopt;
  const Eigen::Matrix3d T = -lu.solve(S2.transpose());
  const Eigen::Matrix3d M = S1 + S2 * T;
  Eigen::Matrix3d Mc; // C1^-1 M, C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]]
  Mc.row(0) = M.row(2) / 2, Mc.row(1) = -M.row(1), Mc.row(2) = M.row(0) / 2;
  const Eigen::EigenSolver<Eigen::Matrix3d> es(Mc);
  std::optional<Eigen::Vector3d> a1;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d v = es.eigenvectors().col(k).real();
    if (std::abs(es.eigenvalues()[k].imag()) < 1e-12 && 4 * v[0] * v[2] - v[1] * v[1] > 0) a1 = v;
  }
  if (!a1) return std::nullopt;
  const Eigen::Vector3d a2 = T * *a1;
  const double A = (*a1)[0], B = (*a1)[1], C = (*a1)[2], D = a2[0], E = a2[1], F = a2[2];
  // centre, then the quadratic form's axes
  Eigen::Matrix2d Q;
  Q << A, B / 2, B / 2, C;
  const Eigen::Vector2d c = Q.ldlt().solve(Eigen::Vector2d(-D / 2, -E / 2));
  const double value = A * c.x() * c.x() + B * c.x() * c.y() + C * c.y() * c.y() + D * c.x() + E * c.y() + F;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> qs(Q);
  const double l0 = qs.eigenvalues()[0], l1 = qs.eigenvalues()[1];
  if (!(l0 * value < 0) || !(l1 * value < 0) || !std::isfinite(value)) return std::nullopt;
  // (the conic's sign is free: the major semi-axis is the one of the eigenvalue smallest in size)
  const int major = std::abs(l0) <= std::abs(l1) ? 0 : 1;
  Ellipse2 e;
  e.center = m + scale * c;
  e.major = scale * std::sqrt(-value / qs.eigenvalues()[major]);
  e.minor = scale * std::sqrt(-value / qs.eigenvalues()[1 - major]);
  e.major_axis = qs.eigenvectors().col(major).normalized();
  if (!std::isfinite(e.major) || !std::isfinite(e.minor) || !(e.minor > 0)) return std::nullopt;
  return e;
}

// A start for an elliptic section from the points about a tube instance `t` (near round): the
// points of its segment between a quarter of its radius and 2.5 radii from its axis (an ellipse
// of aspect 2.5 about its inscribed or its circumscribed circle), projected across the axis, and
// the ellipse through them (`fit_ellipse`), fitted again without the points off it by more than 3
// robust deviations (strays, another surface), twice. Without it a round start on an elliptic
// tube locks onto a stretch of its wall (the robust loss sees only the points near the circle):
// it then runs along the minor semi-axis, or off centre. Too few points, a section not seen most
// of the way round (kEllipseStartSectors), an ellipse of aspect kMinEllipseAspect or less, one over kMaxAspect, one
// far from the circle (longer than kMaxAspect radii, its centre beyond its major semi-axis), or
// one that leaves over a fifth of the points beyond the robust scale `c` leave `t` as it is.
std::shared_ptr<FeatureTemplate> with_section_start(const std::vector<Vec3>& world, const FeatureTemplate& t,
                                                    double c) {
  const auto& tube = static_cast<const TubeTemplate&>(t);
  const TubeParams& p = tube.params;
  if (p.radius_u > 1.1 * p.radius_v) return t.clone(); // an ellipse already: the prediction carries it
  const double r = p.radius();
  std::vector<Eigen::Vector2d> across;
  std::array<int, kSectors> sectors{};
  for (const Vec3& w : world) {
    const Vec3 l = p.pose.to_local(w);
    const double rho = std::hypot(l.y(), l.z());
    if (!(rho > 0.25 * r && rho < 2.5 * r) || std::abs(l.x()) > 0.5 * tube.length) continue;
    across.emplace_back(l.y(), l.z());
    ++sectors[sector_of(l)];
  }
  if (across.size() < 30 ||
      std::count_if(sectors.begin(), sectors.end(), [](int k) { return k > 0; }) < kEllipseStartSectors)
    return t.clone();
  std::optional<Ellipse2> e = fit_ellipse(across);
  // each point's distance to an ellipse, to first order
  const auto offsets = [&across](const Ellipse2& e) {
    const Eigen::Vector2d minor_axis(-e.major_axis.y(), e.major_axis.x());
    std::vector<double> off;
    for (const auto& q : across) {
      const Eigen::Vector2d d = q - e.center;
      const double u = d.dot(e.major_axis), v = d.dot(minor_axis);
      const double g = std::hypot(u / e.major, v / e.minor),
                   h = std::hypot(u / (e.major * e.major), v / (e.minor * e.minor));
      off.push_back(h > 0 ? std::abs(g * (g - 1) / h) : e.minor);
    }
    return off;
  };
  for (int pass = 0; pass < 2 && e; ++pass) {
    const std::vector<double> off = offsets(*e);
    std::vector<double> sorted = off;
    const double cut = 3 * 1.4826 * median(sorted) + 1e-9 * r;
    std::vector<Eigen::Vector2d> kept;
    for (std::size_t i = 0; i < across.size(); ++i)
      if (off[i] <= cut) kept.push_back(across[i]);
    if (kept.size() < 30) break;
    e = fit_ellipse(kept);
  }
  // the ellipse must be the points' own: 80% of them within the robust scale c of it (where the
  // region holds another surface, a crossing tube's wall, it is not)
  if (e) {
    const std::vector<double> off = offsets(*e);
    if (std::count_if(off.begin(), off.end(), [c](double x) { return x <= c; }) < 0.8 * static_cast<double>(off.size()))
      return t.clone();
  }
  // (a round start at the end of an elliptic section's major axis has about its curvature
  // there, b^2 / a: the ellipse may be kMaxAspect times as long and its centre as far)
  if (!e || !(e->major > kMinEllipseAspect * e->minor) || !(e->major <= kMaxAspect * e->minor) ||
      !(e->minor > 0.25 * r) || !(e->major < kMaxAspect * r) || !(e->center.norm() < e->major))
    return t.clone();
  const Vec3 v = p.pose.v(), n = p.pose.normal();
  TubeParams q = p;
  q.pose = pose_along(p.pose.center + e->center.x() * v + e->center.y() * n, p.pose.axis(),
                      e->major_axis.x() * v + e->major_axis.y() * n);
  q.radius_u = e->major;
  q.radius_v = e->minor;
  return std::make_shared<TubeTemplate>(q, tube.length);
}

// Whether a section's semi-axes a >= b (mean radius r) are measured apart: by more than
// kMeasuredApart standard errors of their difference (2 sigma sqrt(2 / n) over the n points within the robust
// scale c of its wall, sigma = c / 3 the noise) and by 1% of r.
bool ellipse_measured(double a, double b, double r, double near, double c) {
  const double se = 2 * (c / 3) * std::sqrt(2 / std::max(near, 1.0));
  return a - b > std::max(kMeasuredApart * se, 0.01 * r);
}

// A fitted tube section in its reported form: `radius_u >= radius_v`, its major axis turned the
// way of `hint` (the one carried along the path: a section's axis has no sign), and round, with
// the axis `hint`, unless its ellipse is measured (`ellipse_measured`). A round tube's section
// then does not spin from step to step on noise.
void settle_section(FeatureTemplate& t, const Vec3& hint, const std::vector<Vec3>& pts, double c) {
  auto& tube = static_cast<TubeTemplate&>(t);
  TubeParams& p = tube.params;
  canonicalize(p);
  Eigen::VectorXd d;
  tube.surface_distances(pts, d, nullptr);
  if (!ellipse_measured(p.radius_u, p.radius_v, p.radius(), static_cast<double>((d.array().abs() < c).count()), c)) {
    p.radius_u = p.radius_v = p.radius();
    p.pose = pose_along(p.pose.center, p.pose.axis(), hint);
  } else if (p.pose.normal().dot(hint) < 0) {
    p.pose = pose_along(p.pose.center, p.pose.axis(), -p.pose.normal());
  }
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
std::vector<Vec3> local_region(const PointSetDistance& data, const Vec3& center, const Vec3& axis, double half_length,
                               double reach) {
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
TrackStep fit_start(const PointSetDistance& data, const Vec3& start, double spacing, double length,
                    const std::string& source) {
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
      // (round: a patch of wall in a small ball is fitted nearly as well by two planes, an
      // ellipse of any length; the section is fitted on the start's region, in `track`)
      const InstanceFit f = refit(pts, *tube_instance(c0.center, c0.axis, c0.radius, length), c0.radius,
                                  0.2 * c0.radius, nullptr, Intrinsics::one_scale);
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
  for (std::size_t i :
       data.within(s.center, std::sqrt(half_length * half_length + reach * reach + std::max(lo * lo, hi * hi)))) {
    const Vec3 l = pose.to_local(data.point(i));
    if (std::abs(l.x()) <= half_length && std::abs(l.y()) <= reach && l.z() >= lo && l.z() <= hi)
      out.push_back(data.point(i));
  }
  return out;
}

// Why the data does not support a ridge instance (empty where it does): its crest lies off the
// data (no point within three noise levels, five spacings and a tenth of its height of it: a
// random spot of a sampled surface has none within five spacings in 3e-8 of the draws, within
// 2.5 in 1.3%, which stopped an edited ridge's track), or its height is beyond the
// spread of its points along its normal (half again their 2% to 98% range and three noise
// levels): a template flown off its data, a "ridge" fitted across a cylinder. `pts`: the
// instance's region.
std::string ridge_unsupported(const PointSetDistance& data, const std::vector<Vec3>& pts, const TrackStep& s,
                              double noise, double spacing) {
  const double h = s.value("height");
  const Vec3 crest = s.center + h * s.normal();
  const double reach = 3 * noise + 5 * spacing + 0.1 * std::abs(h), off = data.closest(crest).distance;
  char text[240];
  if (!(off <= reach)) {
    std::snprintf(text, sizeof text,
                  "the ridge's crest at (%.4g, %.4g, %.4g) lies %.4g from the data (more than %.4g: three noise "
                  "levels, five spacings and a tenth of its height)",
                  crest.x(), crest.y(), crest.z(), off, reach);
    return text;
  }
  std::vector<double> along;
  for (const Vec3& p : pts) along.push_back((p - s.center).dot(s.normal()));
  const double spread = along.size() >= 10 ? quantile(along, 0.98) - quantile(along, 0.02) : 0.0;
  if (!(std::abs(h) <= 1.5 * spread + 3 * noise)) {
    std::snprintf(text, sizeof text, "the ridge's height %.4g is beyond its points' spread along its normal (%.4g)", h,
                  spread);
    return text;
  }
  return "";
}

// The first ridge instance: Algorithm 1's ridge-versus-plane test on balls of growing size
// around the start, until the ball holds the ridge's whole foot with flat ground either side
// (radius at least 2.5 half-widths beyond the crest, measured from the start: an off-crest start's
// ball must reach past the far foot). A ridge no ball that large confirmed is tried once more on
// the points about its own crest across the start, 2.5 half-widths either side: the same ridge there (height
// and half-width within a quarter, axis within 20 degrees, crest within a quarter half-width) or
// none (a small ball over a ridge's foot takes the foot's bend for a ridge of its own); on a strip
// of it 3 half-widths long, where a curved ridge is straight.
TrackStep fit_ridge_start(const PointSetDistance& data, const Vec3& start, double spacing, double length, Engine engine,
                          const std::string& source) {
  // the ridge a ball about `at` of radius R holds, across `at`, and the ball's noise (none where the
  // ball holds no ridge of the surface with `at` over its foot and near its surface)
  // (`strip`: only the ball's points within `strip` of `at` along that ridge's axis and 2.5 of its
  // half-widths across it: a short piece of a curved ridge is straight)
  const auto ridge_in = [&](const Vec3& at, double R, double* noise,
                            const TrackStep* strip = nullptr) -> std::optional<TrackStep> {
    std::vector<std::size_t> idx = data.within(at, R);
    if (strip) {
      const Pose frame = Pose::from_axes(at, strip->normal(), strip->axis);
      std::vector<std::size_t> kept;
      for (std::size_t i : idx) {
        const Vec3 l = frame.to_local(data.point(i));
        if (std::abs(l.x()) <= 1.5 * strip->width() && std::abs(l.y()) <= 2.5 * strip->width()) kept.push_back(i);
      }
      idx = std::move(kept);
    }
    if (idx.size() < 60 || idx.size() > 40000) return std::nullopt;
    Geometry g;
    g.points.reserve(idx.size());
    for (std::size_t i : idx) g.points.push_back(to_point(data.point(i)));
    Region region;
    try {
      region = prepare_region(g, source, engine);
    } catch (const InvalidInput&) { // a small ball of collinear or identical points: grow it
      return std::nullopt;
    }
    // a ridge only where it explains the ball clearly better than a plane (Algorithm 1's test)
    RecognizeOptions ro;
    ro.types = {TemplateType::ridge};
    ro.fit.engine = engine;
    const Recognition rec = recognize(region, ro);
    // (on the strip the ridge fitted there, found or not, where it halves the base plane's
    // sigma: on an exact mesh of a curved ridge the straight ridge misses by more than the
    // mesh's noise, and the base alone wins by BIC, taking the crest for strays)
    const FitResult& fitted = rec.candidates.front();
    if (strip ? !(fitted.sigma < 0.5 * fitted.plane_sigma) : rec.type != TemplateType::ridge) return std::nullopt;
    const auto* ridge = dynamic_cast<const RidgeTemplate*>(fitted.fitted.get());
    if (ridge == nullptr) return std::nullopt;
    const RidgeParams& p = ridge->params;
    TrackStep s;
    s.axis = p.pose.axis();
    s.center = p.pose.center + (at - p.pose.center).dot(s.axis) * s.axis; // across the start
    // the instance on the strip of its region: a step long, two half-widths either side
    auto instance = std::make_shared<RidgeTemplate>(*ridge);
    instance->patch.length_x = length, instance->patch.length_y = 4 * p.half_width;
    s.instance = moved(*instance, Pose{s.center, p.pose.rotation});
    *noise = region.noise * region.scale;
    const Vec3 l = p.pose.to_local(at);
    Eigen::VectorXd d;
    s.instance->surface_distances({at}, d);
    if (!(p.half_width > 2 * spacing) || !(std::abs(p.height) > 4 * *noise) || !(p.half_width < R) ||
        !(std::abs(p.height) < R) || !(std::abs(l.y()) < p.half_width) || !(std::abs(d[0]) < 0.25 * p.half_width))
      return std::nullopt;
    return s;
  };
  std::optional<TrackStep> found, candidate;
  double noise = 0;
  for (double R = 8 * spacing; R < 300 * spacing; R *= 1.5) {
    if (data.within(start, R).size() > 40000) break;
    double n = 0;
    const std::optional<TrackStep> s = ridge_in(start, R, &n);
    if (!s) continue;
    candidate = s, noise = n;
    const double off = std::abs(Pose::from_axes(s->center, s->normal(), s->axis).to_local(start).y());
    if (R >= 2.5 * s->width() + off) {
      found = s;
      break;
    }
  }
  if (!found && candidate) {
    // (its own crest's ball: the same ridge there, or none)
    const double w = candidate->width(), h = candidate->value("height");
    double n = 0;
    const std::optional<TrackStep> again =
        ridge_in(candidate->center + h * candidate->normal(), 3 * w, &n, &*candidate);
    if (again && std::abs(again->width() / w - 1) < 0.25 && std::abs(std::abs(again->value("height") / h) - 1) < 0.25 &&
        std::abs(again->axis.dot(candidate->axis)) > std::cos(20 * M_PI / 180) &&
        (again->center - candidate->center).norm() < 0.25 * w)
      found = candidate;
  }
  if (!found) throw InvalidInput(source, "no ridge fits the data near the start point");
  const std::string why = ridge_unsupported(data, ridge_region(data, *found, found->width()), *found, noise, spacing);
  if (!why.empty()) throw InvalidInput(source, "no ridge fits the data near the start point: " + why);
  return *found;
}

// ---- the driver -----------------------------------------------------------------------------------

// What Algorithm 2 needs from the type it tracks: where an instance's data lies, and (for a
// ridge) the part of it that must stay covered ahead. Distances and refits are the instance's.
struct InstanceModel {
  const PointSetDistance& data;
  TemplateType type;
  double half_length_per_step; // the local region reaches this many steps either way of the center
  double spacing;              // the data's point spacing (`point_spacing`)

  // (`reach`: a tube's region reaches this many widths from its axis)
  std::vector<Vec3> region(const TrackStep& s, double half_length, double reach = 1.6) const {
    if (type == TemplateType::ridge) return ridge_region(data, s, half_length);
    return local_region(data, s.center, s.axis, half_length, reach * s.width());
  }
  std::vector<double> distances(const std::vector<Vec3>& pts, const TrackStep& s) const {
    Eigen::VectorXd d;
    s.instance->surface_distances(pts, d);
    return {d.data(), d.data() + d.size()};
  }
  // Refits `start` on `pts` with the robust scale c: the instance, and the path's center and axis.
  TrackStep fit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm = nullptr,
                Intrinsics mode = Intrinsics::free) const {
    // A tube's section. Where the start is round and the points about it show an ellipse
    // (`with_section_start`, about the start's axis) the section is fitted free from that ellipse
    // and settled (round again unless the ellipse is measured); else it is refitted round. (A
    // free fit from a circle is degenerate in its turn and slow, and lands where rounding takes
    // it; and an elliptic tube is, over a short stretch, a round one of its minor radius tilted:
    // a round refit first would turn the axis to it, and the section about that axis is no longer
    // the tube's.) An elliptic start is refitted free.
    InstanceFit f;
    const bool section = type == TemplateType::tube && mode == Intrinsics::free;
    if (section && kind_turns_freely(*start.instance)) {
      const std::shared_ptr<FeatureTemplate> elliptic = with_section_start(pts, *start.instance, c);
      f = refit(pts, *start.instance, start.width(), c, warm, Intrinsics::one_scale);
      if (!kind_turns_freely(*elliptic)) {
        // the ellipse where it explains the points better than the circle does (not where it
        // takes in a neighbouring tube's wall as well as this one's)
        InstanceFit e = refit(pts, *elliptic, start.width(), c, nullptr, Intrinsics::free);
        if (e.loss < f.loss) {
          f = std::move(e);
          settle_section(*f.instance, start.normal(), pts, c);
        }
      }
    } else if (section && sectors_seen(pts, static_cast<const TubeTemplate&>(*start.instance)) < kSectionSectors) {
      // an elliptic section seen only part of the way round (a patch of the wall missing) does
      // not determine its semi-axes and turn: it is carried as predicted, the pose refitted
      WarmStart held;
      f = refit(pts, *start.instance, start.width(), c, &held, Intrinsics::held);
    } else {
      f = refit(pts, *start.instance, start.width(), c, warm, mode);
      if (section) settle_section(*f.instance, start.normal(), pts, c);
    }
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
      count +=
          (p - s.center).dot(s.axis) > 0 && (type != TemplateType::ridge || std::abs((p - s.center).dot(across)) < w);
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

// The length of a step's instance along the path (a tube's segment, a ridge's strip).
double segment_length(const TrackStep& s) {
  if (const auto* tube = dynamic_cast<const TubeTemplate*>(s.instance.get())) return tube->length;
  if (const Patch* patch = s.instance ? s.instance->base_patch() : nullptr) return patch->length_x;
  return 0.8 * s.local_radius();
}

// The share of the points about a tube instance (within 1.5 of its major radii of its center)
// that lie on its wall (within a fifth of its mean radius of the cylinder): a ball about a tube
// holds its wall only (the bundled tubes' starts, the aorta's bent ones too: 0.95 to 1); a
// closed blob of about the tube's size, a sphere from its middle, leaves a third of its points or
// more, its caps, off any cylinder.
double on_wall_share(const PointSetDistance& data, const TrackStep& s) {
  std::vector<Vec3> near;
  for (std::size_t i : data.within(s.center, 1.5 * s.width())) near.push_back(data.point(i));
  if (near.empty()) return 0;
  Eigen::VectorXd d;
  s.instance->surface_distances(near, d);
  std::size_t on = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i) on += std::abs(d[i]) <= 0.2 * s.local_radius();
  return static_cast<double>(on) / static_cast<double>(near.size());
}

// Whether a point lies inside one of the tube instances (within its segment and its mean radius
// of its axis).
bool inside_any(const Vec3& p, const std::vector<TrackStep>& steps) {
  for (const TrackStep& e : steps) {
    const Vec3 d = p - e.center;
    const double along = d.dot(e.axis), half = 0.5 * segment_length(e) + 0.25 * e.local_radius();
    if (std::abs(along) <= half && (d - along * e.axis).norm() < e.local_radius()) return true;
  }
  return false;
}

struct Direction1 {
  std::vector<TrackStep> steps; // after the start, in tracking order
  TrackStop stopped_because = TrackStop::none;
  std::string detail; // why, in words (`Track::stop_detail`)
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
  std::shared_ptr<FeatureTemplate> next =
      with_length(*moved(*last.instance, pose_along(c.center, c.axis, last.normal())), step);
  if (auto* tube = dynamic_cast<TubeTemplate*>(next.get())) {
    // a loft: each semi-axis carried on at its rate over the last steps (the least-squares slope
    // of its logarithm over up to 5 steps, at most 10% a step), as the pose is; a round section
    // by the rate of its mean radius, so that it stays round (a round and an elliptic section are
    // refitted differently)
    const std::size_t m = std::min<std::size_t>(so_far.size(), 5);
    const auto rate = [&](const std::function<double(const TubeParams&)>& of) {
      double sx = 0, sy = 0, sxx = 0, sxy = 0;
      for (std::size_t i = 0; i < m; ++i) {
        const double x = static_cast<double>(i),
                     y = std::log(of(static_cast<const TubeTemplate&>(*so_far[so_far.size() - m + i].instance).params));
        sx += x, sy += y, sxx += x * x, sxy += x * y;
      }
      const double md = static_cast<double>(m);
      return std::exp(std::clamp((md * sxy - sx * sy) / (md * sxx - sx * sx), -0.1, 0.1));
    };
    if (m >= 3) {
      TubeParams& p = tube->params;
      if (p.radius_u == p.radius_v) {
        p.radius_u = p.radius_v = p.radius_u * rate([](const TubeParams& q) { return q.radius(); });
      } else {
        const double fu = rate([](const TubeParams&q) { return q.radius_u; }),
                     fv = rate([](const TubeParams&q) { return q.radius_v; });
        p.radius_u *= fu, p.radius_v *= fv;
        canonicalize(p);
      }
    }
  }
  c.instance = next;
  return c;
}

// How far a track has got: its steps so far, and the data's points its steps have passed (each
// step's region over the share of it a step advances: a region reaches `half_length_per_step`
// steps either way of its center).
struct TrackProgress {
  int steps = 0;
  double covered = 0;
};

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

// `step` is the start's; unless `fixed_step`, each step is that times the last instance's
// local radius over the start's.
Direction1 track_one_way(const InstanceModel& model, const TrackStep& first, const Vec3& travel, double step,
                         bool fixed_step, double noise, double gate, const TrackOptions& o, TrackProgress& counter,
                         const std::vector<TrackStep>& other = {}, const std::vector<TrackStep>& avoid = {}) {
  Direction1 out;
  std::vector<TrackStep> so_far{first};
  so_far.back().axis = travel.normalized();
  so_far.back().instance = moved(*first.instance, pose_along(first.center, travel, first.normal()));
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
    const TrackStep pred = predict(so_far, step_k, o.estimator, o.bspline_window);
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
             (model.type == TemplateType::ridge &&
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
    // a tube's step refitted round from a circle of `r` (the same radius both ways)
    const auto round_fit = [&](double r) {
      TrackStep round = pred;
      auto section = std::make_shared<TubeTemplate>(static_cast<const TubeTemplate&>(*pred.instance));
      section->params.radius_u = section->params.radius_v = r;
      round.instance = section;
      // (warm-started as a round step is: from the identity, BFGS's first step can take a
      // circle about a division's two branches)
      return model.fit(pts, round, c, o.warm_start ? &warm : nullptr, Intrinsics::one_scale);
    };
    TrackStep s = model.fit(pts, pred, c, o.warm_start ? &warm : nullptr);
    bool round_refit = false;
    if (model.type == TemplateType::tube) {
      // A section that changed by more than kSectionChange from the one two local radii back (or longer
      // than kMaxAspect) is not the tube's: at a crossing an ellipse takes in the other branch's
      // wall, a step at a time. The step is refitted round from a circle of the predicted
      // section's mean radius, as a round tube's is (a crossing is then gone straight through,
      // and where a vessel widens into its trunk the circle follows it).
      const std::size_t back = std::min<std::size_t>(
          so_far.size() - 1, static_cast<std::size_t>(std::ceil(2 * last.local_radius() / step_k)));
      const TubeParams& was = static_cast<const TubeTemplate&>(*so_far[so_far.size() - 1 - back].instance).params;
      const TubeParams& now = static_cast<const TubeTemplate&>(*s.instance).params;
      if (std::abs(std::log(now.radius_u / was.radius_u)) > kSectionChange ||
          std::abs(std::log(now.radius_v / was.radius_v)) > kSectionChange ||
          !(now.radius_u <= kMaxAspect * now.radius_v)) {
        s = round_fit(pred.local_radius());
        round_refit = true;
      }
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
    // (a ridge's step also where the data supports it: its crest on the data, its height within
    // its points' spread, `ridge_unsupported`)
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
      if (why.empty() && model.type == TemplateType::ridge) {
        const std::string unsupported = ridge_unsupported(model.data, pts, t, local_noise, model.spacing);
        if (!unsupported.empty()) why = "step " + std::to_string(k + 1) + ": " + unsupported;
      }
      return why.empty();
    };
    bool passes = finish(s);
    // an elliptic section that fails: the step once more round (where a vessel widens into a
    // division's merged lumen, a circle follows it where the ellipse does not)
    if (!passes && model.type == TemplateType::tube && !round_refit && !kind_turns_freely(*s.instance)) {
      TrackStep t = round_fit(pred.local_radius());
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
// given direction) until each end.
Track track(const InstanceModel& model, TrackStep first, const Vec3& start, double spacing, const TrackOptions& o,
            Clock::time_point t0, const std::string& source) {
  Track track;
  track.type = model.type;
  const double width0 = first.width();
  // noise: the MAD of the distances across the start, refitting with the scale it gives, twice;
  // the region gathered again about each refit (a tube's elliptic section, found in the first,
  // reaches beyond the round start's region)
  // (the first reaches further: a round start on an elliptic tube may sit off its centre, on a
  // stretch of its wall)
  std::vector<Vec3> region = model.region(first, model.half_length_per_step * step_for(o, first), 2.0);
  double noise = 0.1 * spacing, c = 0.1 * width0;
  for (int pass = 0; pass < 3 && region.size() >= 20; ++pass) {
    first = model.fit(region, first, c);
    first.instance = with_length(*first.instance, step_for(o, first));
    if (pass == 2) break; // (the third fit is on the region of the second's section)
    region = model.region(first, model.half_length_per_step * step_for(o, first));
    std::vector<double> d = model.distances(region, first);
    const double m = median(d);
    for (double& x : d) x = std::abs(x - m);
    noise = std::max(1.4826 * median(d), 0.1 * spacing);
    c = std::max(3 * noise, 0.02 * first.width());
  }
  // a ridge's first instance where its data supports it: its crest on the data and its height
  // within its points' spread (checked at the start's search on its own ball, and here again on
  // the strip and noise the steps are judged by, which the search did not have)
  if (model.type == TemplateType::ridge) {
    const std::string why = ridge_unsupported(model.data, region, first, noise, spacing);
    if (!why.empty()) throw InvalidInput(source, "no ridge fits the data near the start point: " + why);
  }
  track.step = step_for(o, first);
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
  first.instance = moved(*first.instance, pose_along(first.center, ahead, first.normal()));
  // a tube must be seen at least 5 twelfths of the way round at its start: a plane's points lie
  // on one side of any circle fitted to them (such a track ends at the gate, one step long)
  // (over a stretch of at least a radius: a short step's slab may hold one ring of a mesh's vertices)
  // and the points about it must be mostly its wall (`on_wall_share`: not a sphere's)
  const double slab = std::max(model.half_length_per_step * track.step, 0.5 * first.local_radius());
  std::string unseen;
  if (model.type == TemplateType::tube) {
    const int sectors =
        sectors_seen(model.region(first, slab), static_cast<const TubeTemplate&>(*first.instance), slab);
    const double share = sectors >= kStartSectors ? on_wall_share(model.data, first) : 1.0;
    char text[200];
    if (sectors < kStartSectors)
      std::snprintf(text, sizeof text,
                    "the tube at the start is seen %d twelfths of the way round (a tube's wall %d or more)", sectors,
                    kStartSectors);
    else if (!(share >= kStartWallShare))
      std::snprintf(
          text, sizeof text,
          "%.0f%% of the points about the tube at the start lie on its wall (a tube's %.0f%% or more): not a tube",
          100 * share, 100 * kStartWallShare);
    else
      text[0] = 0;
    unseen = text;
  }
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
    back.instance = moved(*first.instance, pose_along(first.center, -ahead, first.normal()));
    backward = track_one_way(model, back, -ahead, track.step, o.step > 0, noise, track.gate, o, counter, forward.steps);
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
  track.stop_detail = forward.detail;
  track.stop_detail_back = backward.detail;
  for (std::size_t i = 1; i < track.steps.size(); ++i)
    track.length += (track.steps[i].center - track.steps[i - 1].center).norm();
  if (track.closed && track.steps.size() > 1)
    track.length += (track.steps.front().center - track.steps.back().center).norm();
  track.time_s = seconds_since(t0);
  return track;
}

// ---- trees ----------------------------------------------------------------------------------------

// Which of `pts` lie on the wall of a tube instance of `steps` (within `tol` of it, inside its
// segment): the points a track explains.
std::vector<bool> explained(const std::vector<Vec3>& pts, const std::vector<TrackStep>& steps, double tol) {
  std::vector<bool> out(pts.size(), false);
  if (pts.empty()) return out;
  Vec3 lo = pts[0], hi = pts[0];
  for (const Vec3& p : pts) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const Vec3 mid = 0.5 * (lo + hi);
  const double span = 0.5 * (hi - lo).norm();
  for (const TrackStep& e : steps) {
    const double half = 0.5 * segment_length(e) + 0.25 * e.local_radius();
    if ((e.center - mid).norm() > span + half + 2 * e.width()) continue;
    Eigen::VectorXd d;
    e.instance->surface_distances(pts, d, nullptr);
    for (std::size_t i = 0; i < pts.size(); ++i)
      if (!out[i] && std::abs(d[static_cast<Eigen::Index>(i)]) <= tol &&
          std::abs((pts[i] - e.center).dot(e.axis)) <= half)
        out[i] = true;
  }
  return out;
}

// Algorithm 2 grown into a tree: where a branch ends at the gate, or its wall has
// points beside it that it does not explain, the region there is searched for tubes not yet
// tracked; each is tracked both ways from a start in it, away from the branch to its own end and
// back until it runs into the tracked tubes (the junction), and searched from in turn.
// Where branches meet, the steps whose sections span the crotch go (`clear_junction`); a path
// found from a division that runs on through it into another branch is split there. A closed
// track is not grown: a crossing is gone straight through (its section stays the tube's, so
// the track neither stops nor leaves unexplained wall beside it).
class TreeGrower {
 public:
  TreeGrower(const InstanceModel& model, const PointSetDistance& data, double spacing, const TrackOptions& o,
             const std::string& source, Track& track)
      : model_(model), data_(data), spacing_(spacing), o_(o), source_(source), track_(track) {}

  void grow() {
    TrackBranch root;
    root.id = 0, root.parent = -1, root.steps = track_.steps, root.stopped_because = track_.stopped_because,
    root.stopped_inward = track_.stopped_back;
    root.stop_detail = track_.stop_detail;
    branches_.push_back(root);
    for (const TrackStep& s : track_.steps) all_.push_back(s);
    counter_.steps = static_cast<int>(track_.steps.size());
    for (const TrackStep& s : track_.steps)
      counter_.covered += static_cast<double>(s.points) / (2 * model_.half_length_per_step);
    // the ends of the first branch where it may divide (`may_divide`), then each new branch's far end
    std::vector<std::pair<int, bool>> ends; // (branch, its last step: else its first)
    if (may_divide(track_.stopped_because)) ends.emplace_back(0, true);
    if (may_divide(track_.stopped_back)) ends.emplace_back(0, false);
    for (std::size_t k = 0; k < ends.size() && branches_.size() < kMaxTreeBranches; ++k) {
      const auto [id, last] = ends[k];
      TrackBranch& branch = branches_[static_cast<std::size_t>(id)];
      TrackStep end = last ? branch.steps.back() : branch.steps.front();
      if (!last) end.axis = -end.axis; // pointing out of the branch
      // A track that ends at the gate where its tube divides may have run on past the division
      // with sections that span its branches (an ellipse about both): its last steps whose major
      // semi-axis is 1.2 times the branch's median or more. The branches are searched for from
      // the step before them, without them, and those of its steps that lie inside the branches
      // found go (the overrun with them). (Not at an end where the data ended: a loft widens
      // to its end.)
      std::vector<double> majors;
      for (const TrackStep& s : branch.steps) majors.push_back(s.width());
      const double typical = median(majors);
      std::size_t overrun = 0;
      const bool at_gate = (last ? branch.stopped_because : branch.stopped_inward) == TrackStop::gate;
      while (at_gate && overrun + 2 < branch.steps.size() &&
             (last ? branch.steps[branch.steps.size() - 1 - overrun] : branch.steps[overrun]).width() >= 1.2 * typical)
        ++overrun;
      const TrackStep& kept_end = last ? branch.steps[branch.steps.size() - 1 - overrun] : branch.steps[overrun];
      end.center = kept_end.center;
      const double r = kept_end.local_radius();
      // (searched for along the axis of the step two radii before the end: where a tube divides,
      // its last steps may have turned into one of the branches, the other then lying behind them)
      {
        const std::size_t n = branch.steps.size();
        const std::size_t back = std::min<std::size_t>(
            n - 1 - overrun, static_cast<std::size_t>(std::ceil(2 * r / step_for(o_, kept_end))) + overrun);
        const TrackStep& steady = last ? branch.steps[n - 1 - back] : branch.steps[back];
        end.axis = last ? steady.axis : Vec3(-steady.axis);
      }
      std::vector<TrackStep> keep;
      for (const TrackBranch& b : branches_)
        for (std::size_t i = 0; i < b.steps.size(); ++i)
          if (b.id != id || (last ? i + overrun < b.steps.size() : i >= overrun)) keep.push_back(b.steps[i]);
      // searched again with the branches found (one may have taken the first seeds), then over
      // twice the distance (a thin branch's end reaches into a wider trunk)
      std::vector<int> children;
      for (const double reach : {1.0, 2.0})
        for (bool more = true; more && branches_.size() < kMaxTreeBranches;) {
          const std::vector<int> found = search(id, end.center, end.axis, reach * r, true, keep);
          for (int child : found) {
            children.push_back(child);
            const std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(child)].steps;
            keep.insert(keep.end(), st.begin(), st.end());
          }
          more = !found.empty();
        }
      if (children.empty()) continue;
      std::vector<TrackStep> theirs;
      for (int child : children) {
        const TrackBranch& c = branches_[static_cast<std::size_t>(child)];
        theirs.insert(theirs.end(), c.steps.begin(), c.steps.end());
        if (may_divide(c.stopped_because)) ends.emplace_back(child, true);
      }
      TrackBranch& trimmed = branches_[static_cast<std::size_t>(id)];
      for (std::size_t i = 0; i < overrun; ++i)
        last ? trimmed.steps.pop_back() : void(trimmed.steps.erase(trimmed.steps.begin()));
      while (trimmed.steps.size() > 2 &&
             inside_any(last ? trimmed.steps.back().center : trimmed.steps.front().center, theirs))
        last ? trimmed.steps.pop_back() : void(trimmed.steps.erase(trimmed.steps.begin()));
      (last ? trimmed.stopped_because : trimmed.stopped_inward) = TrackStop::junction;
      add_junction(id, last ? trimmed.steps.back().center : trimmed.steps.front().center, children);
      rebuild_all();
    }
    // side branches: walls beside a branch's steps that no branch explains
    for (std::size_t b = 0; b < branches_.size() && branches_.size() < kMaxTreeBranches; ++b) {
      const std::vector<TrackStep> st = branches_[b].steps;
      for (std::size_t i = 0; i < st.size() && branches_.size() < kMaxTreeBranches; ++i) {
        const TrackStep& s = st[i];
        const double r = s.local_radius();
        std::vector<Vec3> beside;
        for (std::size_t j : data_.within(s.center, 3 * s.width() + segment_length(s))) {
          const Vec3 d = data_.point(j) - s.center;
          const double along = d.dot(s.axis), radial = (d - along * s.axis).norm();
          if (std::abs(along) <= 0.5 * segment_length(s) && radial > 1.5 * s.width() && radial < 3 * s.width())
            beside.push_back(data_.point(j));
        }
        const std::vector<bool> known = explained(beside, all_, tol(r));
        std::vector<Vec3> unknown;
        for (std::size_t j = 0; j < beside.size(); ++j)
          if (!known[j]) unknown.push_back(beside[j]);
        if (static_cast<double>(unknown.size()) < std::max(20.0, 0.25 * static_cast<double>(s.points))) continue;
        Vec3 out = Vec3::Zero();
        for (const Vec3& p : unknown) out += p - s.center;
        out -= out.dot(s.axis) * s.axis;
        if (!(out.norm() > 0)) continue;
        const std::vector<int> children = search(static_cast<int>(b), s.center, out.normalized(), r, false, all_);
        if (children.empty()) continue;
        // (the junction between each child's first step and the branch's step nearest it)
        std::vector<int> ids{static_cast<int>(b)};
        Vec3 centre = Vec3::Zero();
        for (int child : children) {
          ids.push_back(child);
          const Vec3& first = branches_[static_cast<std::size_t>(child)].steps.front().center;
          centre += first + st[nearest(st, first)].center;
        }
        junctions_.push_back({centre / static_cast<double>(2 * children.size()), ids});
        for (int child : children)
          if (may_divide(branches_[static_cast<std::size_t>(child)].stopped_because)) {
            const TrackStep tip = branches_[static_cast<std::size_t>(child)].steps.back();
            const std::vector<int> grandchildren = search(child, tip.center, tip.axis, tip.local_radius(), true, all_);
            if (!grandchildren.empty()) add_junction(child, tip.center, grandchildren);
          }
      }
    }
    merge_junctions();
    for (const TrackJunction& j : junctions_) clear_junction(j);
    if (branches_.size() > 1) {
      for (TrackBranch& b : branches_)
        for (std::size_t i = 0; i < b.steps.size(); ++i) b.steps[i].index = static_cast<int>(i);
      // the first branch is the track's steps (trimmed where it divides); the track's own stops
      // keep why it ended there (INTERFACE.md's words: `junction` is a branch's, in `branches`)
      track_.steps = branches_[0].steps;
      track_.length = 0;
      for (std::size_t i = 1; i < track_.steps.size(); ++i)
        track_.length += (track_.steps[i].center - track_.steps[i - 1].center).norm();
      track_.branches = branches_;
      track_.junctions = junctions_;
      track_.branch_limit = branches_.size() >= kMaxTreeBranches;
    }
  }

 private:
  void rebuild_all() {
    all_.clear();
    for (const TrackBranch& b : branches_) all_.insert(all_.end(), b.steps.begin(), b.steps.end());
  }

  // The junction of `parent` (at its step `end`) and `children`: between that step and their
  // first steps.
  void add_junction(int parent, const Vec3& end, const std::vector<int>& children) {
    Vec3 centre = end;
    std::vector<int> ids{parent};
    for (int child : children)
      ids.push_back(child), centre += branches_[static_cast<std::size_t>(child)].steps.front().center;
    junctions_.push_back({centre / static_cast<double>(children.size() + 1), ids});
  }

  // An end where the tube may divide: the gate, or the data ending (a thin branch's region holds
  // few points where it opens into a wider trunk). Where the scan ends, nothing is found there.
  static bool may_divide(TrackStop stop) { return stop == TrackStop::gate || stop == TrackStop::left_region; }

  // The step of `st` nearest `at`.
  static std::size_t nearest(const std::vector<TrackStep>& st, const Vec3& at) {
    std::size_t k = 0;
    for (std::size_t i = 1; i < st.size(); ++i)
      if ((st[i].center - at).norm() < (st[k].center - at).norm()) k = i;
    return k;
  }
  // A junction's zone: two of the largest local radius of its branches' steps nearest it.
  double zone_of(const TrackJunction& j) const {
    double zone = 0;
    for (int id : j.branches) {
      const std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(id)].steps;
      if (!st.empty()) zone = std::max(zone, 2 * st[nearest(st, j.center)].local_radius());
    }
    return zone;
  }
  // Junctions found apart that lie in each other's zone are one (a bifurcation found both from
  // the end of one branch and from the side of another): their branches together, the first
  // one's parent first, at the mean of their centers.
  void merge_junctions() {
    for (std::size_t a = 0; a < junctions_.size(); ++a)
      for (std::size_t b = a + 1; b < junctions_.size();) {
        if ((junctions_[a].center - junctions_[b].center).norm() <
            std::max(zone_of(junctions_[a]), zone_of(junctions_[b]))) {
          for (int id : junctions_[b].branches)
            if (std::find(junctions_[a].branches.begin(), junctions_[a].branches.end(), id) ==
                junctions_[a].branches.end())
              junctions_[a].branches.push_back(id);
          junctions_[a].center = 0.5 * (junctions_[a].center + junctions_[b].center);
          junctions_.erase(junctions_.begin() + static_cast<std::ptrdiff_t>(b));
        } else {
          ++b;
        }
      }
  }

  // Where branches meet, the wall is no tube's: a step there may fit a circle about two of them
  // (a branch's own radius runs on into the next, or spans the crotch). Of each branch meeting
  // at `j`, the steps within its zone are walked from either side of the junction inwards, from
  // the branch's section beyond the zone (the median radius of the three steps nearest it
  // there) towards the step nearest the junction: a step stays where its radius is within 10% of
  // the last one kept on its side (a vessel widening into its trunk stays; a trunk's radius run
  // on into a narrower branch goes), the nearest step where it follows either side. A side with
  // no steps beyond the zone keeps its steps.
  void clear_junction(const TrackJunction& j) {
    const double zone = zone_of(j);
    for (int id : j.branches) {
      std::vector<TrackStep>& st = branches_[static_cast<std::size_t>(id)].steps;
      if (st.size() < 4) continue;
      const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(st.size()),
                           k = static_cast<std::ptrdiff_t>(nearest(st, j.center));
      const auto inside = [&](std::ptrdiff_t i) {
        return (st[static_cast<std::size_t>(i)].center - j.center).norm() < zone;
      };
      const auto r_of = [&](std::ptrdiff_t i) { return st[static_cast<std::size_t>(i)].local_radius(); };
      std::vector<bool> keep(st.size(), true);
      bool nearest_follows = false, nearest_judged = false;
      for (const std::ptrdiff_t side : {std::ptrdiff_t{-1}, std::ptrdiff_t{1}}) {
        // the steps on this side, from the junction out; the first beyond the zone
        std::ptrdiff_t out = k + side;
        while (out >= 0 && out < n && inside(out)) out += side;
        std::vector<double> ref;
        for (std::ptrdiff_t i = out; i >= 0 && i < n && ref.size() < 3; i += side) ref.push_back(r_of(i));
        if (ref.size() < 3) continue; // (no section beyond the zone here: its steps stay)
        double last = median(ref);
        for (std::ptrdiff_t i = out - side; i != k - side; i -= side) {
          const bool follows = std::abs(r_of(i) / last - 1) <= 0.1;
          if (i == k) {
            nearest_judged = true, nearest_follows = nearest_follows || follows;
          } else if (follows) {
            last = r_of(i);
          } else {
            keep[static_cast<std::size_t>(i)] = false;
          }
        }
      }
      if (nearest_judged && !nearest_follows) keep[static_cast<std::size_t>(k)] = false;
      std::vector<TrackStep> kept;
      for (std::size_t i = 0; i < st.size(); ++i)
        if (keep[i]) kept.push_back(st[i]);
      if (kept.size() >= 3) st = std::move(kept);
    }
  }

  double tol(double r) const { return std::max(4 * track_.noise, 0.1 * r); }

  // Tubes not yet tracked in the region ahead of `from` along `out` (a branch's end, or a side
  // of one of its steps, local radius r): starts among the points there that no branch
  // explains, 1.5 to 3 radii out, each at least a radius from the others; a tube fitted at one
  // (of 0.15 to 4 times r, not inside a tracked tube) is tracked into a branch of `parent`.
  // Returns the new branches.
  std::vector<int> search(int parent, const Vec3& from, const Vec3& out, double r, bool ahead,
                          const std::vector<TrackStep>& tracked) {
    std::vector<Vec3> pts;
    for (std::size_t j : data_.within(from + 1.5 * r * out, 3 * r)) pts.push_back(data_.point(j));
    const std::vector<bool> known = explained(pts, tracked, tol(r));
    std::vector<Vec3> candidates;
    for (std::size_t j = 0; j < pts.size(); ++j) {
      const double dist = (pts[j] - from).norm();
      if (!known[j] && dist > 1.5 * r && dist < 3 * r && (pts[j] - from).dot(out) > (ahead ? 0.5 : 1.0) * r)
        candidates.push_back(pts[j]);
    }
    std::vector<int> found;
    if (candidates.size() < 30) return found;
    // farthest-point seeds, from the candidate farthest out
    std::vector<Vec3> seeds;
    std::size_t first = 0;
    for (std::size_t j = 1; j < candidates.size(); ++j)
      if ((candidates[j] - from).dot(out) > (candidates[first] - from).dot(out)) first = j;
    seeds.push_back(candidates[first]);
    while (seeds.size() < 6) {
      double best = 0;
      std::size_t at = 0;
      for (std::size_t j = 0; j < candidates.size(); ++j) {
        double d = std::numeric_limits<double>::infinity();
        for (const Vec3& q : seeds) d = std::min(d, (candidates[j] - q).norm());
        if (d > best) best = d, at = j;
      }
      if (best < r) break;
      seeds.push_back(candidates[at]);
    }
    std::vector<int> made;
    for (const Vec3& seed : seeds) {
      if (branches_.size() >= kMaxTreeBranches) break;
      // (a branch found from an earlier seed may have taken it)
      std::vector<TrackStep> now = tracked;
      for (int id : made)
        now.insert(now.end(), branches_[static_cast<std::size_t>(id)].steps.begin(),
                   branches_[static_cast<std::size_t>(id)].steps.end());
      if (explained({seed}, now, tol(r))[0]) continue;
      TrackStep child;
      try {
        child = fit_start(data_, seed, spacing_, 1.0, source_);
      } catch (const InvalidInput&) {
        continue;
      }
      const double rc = child.local_radius();
      if (!(rc > 0.15 * r && rc < 4 * r) || inside_any(child.center, now)) continue;
      for (int id : branch_from(parent, child, from, now)) made.push_back(id);
    }
    return made;
  }

  // A tube tracked both ways from a first instance (refitted twice; kept when it passes the gate
  // and lies in no tracked tube), the tracked tubes avoided: its path in order away from
  // `junction` and the two ends' stops. An empty path where it was not kept.
  struct Traced {
    std::vector<TrackStep> path;
    Direction1 inward, outward;
  };
  Traced trace(TrackStep first, const Vec3& junction, const std::vector<TrackStep>& tracked) {
    Traced t;
    const double c = std::max(3 * track_.noise, 0.02 * first.width());
    first.instance = with_length(*first.instance, step_for(o_, first));
    for (int pass = 0; pass < 2; ++pass) {
      const std::vector<Vec3> region = model_.region(first, model_.half_length_per_step * step_for(o_, first));
      if (region.size() < 20) return t;
      first = model_.fit(region, first, c);
      first.instance = with_length(*first.instance, step_for(o_, first));
      first.points = region.size();
      first.objective = model_.objective(region, first, track_.noise);
    }
    if (!(first.objective <= track_.gate) || inside_any(first.center, tracked)) return t;
    const Vec3 away = (first.center - junction).dot(first.axis) >= 0 ? first.axis : Vec3(-first.axis);
    first.axis = away;
    first.instance = moved(*first.instance, pose_along(first.center, away, first.normal()));
    first.iterations = 0;
    const double step = step_for(o_, first);
    t.outward =
        track_one_way(model_, first, away, step, o_.step > 0, track_.noise, track_.gate, o_, counter_, {}, tracked);
    TrackStep back = first;
    back.axis = -away;
    back.instance = moved(*first.instance, pose_along(first.center, -away, first.normal()));
    t.inward =
        track_one_way(model_, back, -away, step, o_.step > 0, track_.noise, track_.gate, o_, counter_, {}, tracked);
    for (auto it = t.inward.steps.rbegin(); it != t.inward.steps.rend(); ++it) {
      TrackStep s = *it;
      s.axis = -s.axis;
      s.instance = moved(*s.instance, pose_along(s.center, s.axis, s.normal()));
      t.path.push_back(s);
    }
    t.path.push_back(first);
    t.path.insert(t.path.end(), t.outward.steps.begin(), t.outward.steps.end());
    return t;
  }

  // Tracks a tube from a first instance at `seed` both ways, the tracked tubes avoided (it stops
  // where it runs into one). A path found from a division may run through it (from one of the other
  // branches into the next, running into no tracked tube): it is split at its step nearest
  // `junction`, and each piece of 3 steps or more becomes a branch of `parent`, in order from the
  // junction outwards. Returns them.
  std::vector<int> branch_from(int parent, const TrackStep& seed, const Vec3& junction,
                               const std::vector<TrackStep>& tracked) {
    Traced t = trace(seed, junction, tracked);
    if (t.path.empty()) return {};
    // Tracked again from its step farthest from the junction (a new start there, round): a start
    // near a division may take in the other branch's wall (an ellipse spanning the crotch) and
    // carry it on outwards; from the branch's far end its own section is tracked back to the
    // junction.
    std::size_t far = 0;
    for (std::size_t i = 1; i < t.path.size(); ++i)
      if ((t.path[i].center - junction).norm() > (t.path[far].center - junction).norm()) far = i;
    try {
      const TrackStep again = fit_start(data_, t.path[far].center, spacing_, 1.0, source_);
      if (again.local_radius() > 0.5 * seed.local_radius() && again.local_radius() < 2 * seed.local_radius()) {
        Traced u = trace(again, junction, tracked);
        if (u.path.size() >= 3) t = std::move(u);
      }
    } catch (const InvalidInput&) {
      // (no tube fits at the far end: the first pass stands)
    }
    const std::vector<TrackStep>& path = t.path;
    const Direction1& inward = t.inward;
    const Direction1& outward = t.outward;
    std::size_t k = 0;
    for (std::size_t i = 1; i < path.size(); ++i)
      if ((path[i].center - junction).norm() < (path[k].center - junction).norm()) k = i;
    // (not a path that ran into a tracked tube: it is one branch, from that end out; a tube
    // passing beside the one searched from, as a bifurcation's other branch does, is not split
    // where it passes nearest)
    if (inward.stopped_because == TrackStop::junction)
      k = 0;
    else if (outward.stopped_because == TrackStop::junction)
      k = path.size();
    std::vector<int> made;
    const auto add = [&](std::vector<TrackStep> steps, const Direction1& far_end) {
      if (steps.size() < 3) return;
      TrackBranch b;
      b.id = static_cast<int>(branches_.size());
      b.parent = parent;
      b.steps = std::move(steps);
      b.stopped_because = far_end.stopped_because;
      b.stop_detail = far_end.detail;
      b.stopped_inward = TrackStop::junction;
      for (const TrackStep& s : b.steps) all_.push_back(s);
      branches_.push_back(b);
      made.push_back(b.id);
    };
    // the piece before the nearest step, turned to run from the junction out
    std::vector<TrackStep> before;
    for (std::size_t i = k; i-- > 0;) {
      TrackStep s = path[i];
      s.axis = -s.axis;
      s.instance = moved(*s.instance, pose_along(s.center, s.axis, s.normal()));
      before.push_back(s);
    }
    add(before, inward);
    add(std::vector<TrackStep>(path.begin() + static_cast<std::ptrdiff_t>(k), path.end()), outward);
    return made;
  }

  const InstanceModel& model_;
  const PointSetDistance& data_;
  double spacing_;
  const TrackOptions& o_;
  const std::string& source_;
  Track& track_;
  std::vector<TrackBranch> branches_;
  std::vector<TrackJunction> junctions_;
  std::vector<TrackStep> all_;
  TrackProgress counter_;
};

} // namespace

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

double TrackStep::local_radius() const {
  if (const auto* tube = dynamic_cast<const TubeTemplate*>(instance.get())) return tube->params.radius();
  return width();
}

double TrackStep::width() const {
  if (!instance) return 0;
  const std::vector<ParameterSpec>& specs = instance->kind().intrinsics();
  const Eigen::VectorXd q = instance->parameters();
  for (std::size_t i = 0; i < specs.size(); ++i)
    if (specs[i].role == ParameterRole::extent) return q[6 + static_cast<Eigen::Index>(i)];
  return 0;
}

namespace {

// A step moved by the similarity `world = o + s R local`.
void move_step(TrackStep& step, const Mat3& R, const Vec3& o, double s) {
  step.center = o + s * R * step.center;
  step.axis = R * step.axis;
  if (step.instance) step.instance = std::shared_ptr<FeatureTemplate>(transformed(*step.instance, R, o, s));
  step.objective *= s, step.prediction_error *= s;
}

// A track of points in their working frame: the points moved into it, the options' lengths
// scaled into it, each step the progress callback sees and the track moved back.
Track tracked_in_frame(const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
                       const std::string& source,
                       Track (*track)(const PointSetDistance&, const Vec3&, const TrackOptions&, const std::string&)) {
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
    out = transformed(track(data, frame.to_local(start), lo, source), Mat3::Identity(), frame.offset, frame.scale);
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

namespace {

Track tracked_tube(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < 30)
    throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a tube needs at least 30");
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, "on or inside a tube", source);
  TrackStep first = fit_start(data, start, spacing, 1.0, source);
  // the instance's length is the step (docs/templates.md's segment length)
  auto tube = std::make_shared<TubeTemplate>(static_cast<const TubeTemplate&>(*first.instance));
  tube->length = step_for(o, first);
  first.instance = tube;
  const InstanceModel model{data, TemplateType::tube, 0.5, spacing};
  Track out = track(model, first, start, spacing, o, t0, source);
  if (o.branches && !out.closed) {
    TreeGrower(model, data, spacing, o, source, out).grow();
    out.time_s = seconds_since(t0);
  }
  return out;
}

Track tracked_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  const auto t0 = Clock::now();
  if (data.size() < 60)
    throw InvalidInput(source, "holds " + std::to_string(data.size()) + " points; a ridge needs at least 60");
  const double spacing = point_spacing(data);
  check_start(data, start, spacing, "on or near a ridge", source);
  require_engine(o.engine);
  TrackStep first = fit_ridge_start(data, start, spacing, 1.0, o.engine, source);
  // the strip is a step long (docs/templates.md's segment length)
  auto ridge = std::make_shared<RidgeTemplate>(static_cast<const RidgeTemplate&>(*first.instance));
  ridge->patch.length_x = step_for(o, first);
  first.instance = ridge;
  return track({data, TemplateType::ridge, 1.0, spacing}, first, start, spacing, o, t0, source);
}

} // namespace

Track track_tube(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  validate(o);
  Track out;
  run_controlled(o.control, [&] { out = tracked_tube(data, start, o, source); });
  return out;
}

Track track_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  validate(o);
  Track out;
  run_controlled(o.control, [&] { out = tracked_ridge(data, start, o, source); });
  return out;
}

Track track_tube(const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
                 const std::string& source) {
  return tracked_in_frame(points, start, o, source,
                          [](const PointSetDistance& d, const Vec3& s, const TrackOptions& lo,
                             const std::string& name) { return tracked_tube(d, s, lo, name); });
}

Track track_ridge(const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
                  const std::string& source) {
  return tracked_in_frame(points, start, o, source,
                          [](const PointSetDistance& d, const Vec3& s, const TrackOptions& lo,
                             const std::string& name) { return tracked_ridge(d, s, lo, name); });
}

} // namespace ffit
