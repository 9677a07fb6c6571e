// The tube's tracking (its extendable kind, extendable.h): the first instance about a start, the
// section fitted at each step (an ellipse where the points show one, settled round where they do
// not), the wall that must be seen round at the start, and the section carried on along the path.
// Built into the extend library, whose driver (extend/src/track.cpp) it plugs into.
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numeric>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "ffit/extend/edits.h"
#include "ffit/extend/extendable.h"
#include "ffit/extend/path.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/templates/tube.h"

namespace ffit {

const TemplateKind& tube_kind();

namespace {

using edits::check_wave;
using edits::Polyline;
using edits::samples_of;
using edits::scale_factors;

bool kind_turns_freely(const FeatureTemplate& t) { return t.kind().turns_freely(t); }

// A tube instance: a cylinder segment of the step's length.
std::shared_ptr<FeatureTemplate> tube_instance(const Vec3& center, const Vec3& axis, double radius, double length) {
  return std::make_shared<TubeTemplate>(
      TubeParams{instances::pose_along(center, axis, any_perpendicular(axis)), radius}, length);
}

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
  q.pose = instances::pose_along(p.pose.center + e->center.x() * v + e->center.y() * n, p.pose.axis(),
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
    p.pose = instances::pose_along(p.pose.center, p.pose.axis(), hint);
  } else if (p.pose.normal().dot(hint) < 0) {
    p.pose = instances::pose_along(p.pose.center, p.pose.axis(), -p.pose.normal());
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

// The instance at the start: balls of growing size around the start, a tube from each of the
// three principal directions of the points in it (from Kasa's circle across), the best kept;
// done when the ball is 1.5 times the radius it finds. The instance's length is `length`.
TrackStep fit_start(const PointSetDistance& data, const Vec3& start, double spacing, double length,
                    const std::string& source) {
  TrackStep best;
  bool found = false;
  for (double R = 6 * spacing; R < 200 * spacing; R *= 1.6) {
    const std::vector<Vec3> pts = instances::gather(data, data.within(start, R));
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
      const InstanceFit f = instances::refit(pts, *tube_instance(c0.center, c0.axis, c0.radius, length), c0.radius,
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
    best.instance = instances::moved(*fit.instance, Pose{best.center, pose.rotation});
    if (R >= 1.5 * best.width() && pts.size() >= 150) break;
  }
  if (!found) throw InvalidInput(source, "no tube fits the data near the start point");
  return best;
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

// ---- edits ---------------------------------------------------------------------------------------

// A tube's path for mapping: samples 0..m (a closed path repeats its first sample at the end),
// each with its frame, its section's semi-axes (`ru` along the section's axis, `rv` square to it;
// `r` their mean) and the section axis's angle from the frame's normal towards its binormal
// (0 for a round tube, whose section turns with the frame); segment i joins samples i and i + 1.
struct Path : Polyline {
  std::vector<double> r, ru, rv, angle;
  std::vector<CurveFrame> frame;
  bool closed = false;

  // The section's frame at fraction f of segment i: the tangent along the segment, the normal
  // interpolated between the samples' and squared to it, turned by the section's angle there.
  void frame_at(std::size_t i, double f, Vec3& t, Vec3& n, Vec3& b) const {
    t = (c[i + 1] - c[i]).normalized();
    const Vec3 m = (1 - f) * frame[i].normal + f * frame[i + 1].normal;
    const Vec3 n0 = (m - m.dot(t) * t).normalized(), b0 = t.cross(n0);
    const double a = (1 - f) * angle[i] + f * angle[i + 1];
    n = std::cos(a) * n0 + std::sin(a) * b0;
    b = t.cross(n);
  }
};

Path path_of(const TrackPath& tp, bool round) {
  Path p;
  p.c = tp.centers, p.r = tp.radii, p.frame = tp.frames, p.closed = tp.closed;
  double last = 0;
  for (std::size_t i = 0; i < tp.size(); ++i) {
    const Eigen::VectorXd& q = tp.intrinsics[i];
    p.ru.push_back(round ? tp.radii[i] : std::max(q[0], 0.1 * tp.radii[i]));
    p.rv.push_back(round ? tp.radii[i] : std::max(q[1], 0.1 * tp.radii[i]));
    // the axis's angle, unwrapped by half turns (an ellipse turned by 180 degrees is itself)
    double a =
        round ? 0.0 : std::atan2(tp.normals[i].dot(tp.frames[i].binormal), tp.normals[i].dot(tp.frames[i].normal));
    if (i > 0) a = last + std::remainder(a - last, M_PI);
    p.angle.push_back(last = a);
  }
  if (tp.closed) {
    p.c.push_back(tp.centers.front()), p.r.push_back(tp.radii.front()), p.frame.push_back(tp.frames.front());
    p.ru.push_back(p.ru.front()), p.rv.push_back(p.rv.front());
    p.angle.push_back(last + std::remainder(p.angle.front() - last, M_PI));
  }
  p.update_arc();
  return p;
}

// Frames of changed centers: rotation-minimizing, the first normal kept.
void reframe(Path& p, bool closed) {
  TrackPath tp;
  tp.closed = closed;
  tp.centers.assign(p.c.begin(), p.c.end() - (closed ? 1 : 0));
  const Vec3 first = p.frame.front().normal;
  tp.update(&first);
  p.frame = tp.frames;
  if (closed) p.frame.push_back(tp.frames.front());
  p.update_arc();
}

// Where a point sits relative to the tube.
struct TubeCoordinates {
  bool inside = false;
  std::size_t segment = 0;
  double f = 0;        // fraction along the segment
  double along = 0;    // offset along the segment's tangent (beyond the path's ends)
  double x = 0, y = 0; // across, along the section's axis in its semi-axis ru and square to it in rv
};

class TubeTracking final : public ExtendableKind {
 public:
  TemplateType type() const override { return TemplateType::tube; }
  std::size_t least_points() const override { return 30; }
  std::string start_lies() const override { return "on or inside a tube"; }
  double half_length_per_step() const override { return 0.5; }
  bool branches() const override { return true; }

  TrackStep first_instance(const PointSetDistance& data, const Vec3& start, double spacing, const TrackOptions&,
                           const std::string& source) const override {
    return fit_start(data, start, spacing, 1.0, source);
  }

  // (`reach`: the region reaches this many widths from the axis)
  std::vector<Vec3> region(const PointSetDistance& data, const TrackStep& s, double half_length,
                           double reach) const override {
    return instances::about_axis(data, s.center, s.axis, half_length, reach * s.width());
  }

  // The section. Where the start is round and the points about it show an ellipse
  // (`with_section_start`, about the start's axis) the section is fitted free from that ellipse
  // and settled (round again unless the ellipse is measured); else it is refitted round. (A
  // free fit from a circle is degenerate in its turn and slow, and lands where rounding takes
  // it; and an elliptic tube is, over a short stretch, a round one of its minor radius tilted:
  // a round refit first would turn the axis to it, and the section about that axis is no longer
  // the tube's.) An elliptic start is refitted free.
  InstanceFit refit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm,
                    Intrinsics mode) const override {
    if (mode != Intrinsics::free) return instances::refit(pts, *start.instance, start.width(), c, warm, mode);
    InstanceFit f;
    if (kind_turns_freely(*start.instance)) {
      const std::shared_ptr<FeatureTemplate> elliptic = with_section_start(pts, *start.instance, c);
      f = instances::refit(pts, *start.instance, start.width(), c, warm, Intrinsics::one_scale);
      if (!kind_turns_freely(*elliptic)) {
        // the ellipse where it explains the points better than the circle does (not where it
        // takes in a neighbouring tube's wall as well as this one's)
        InstanceFit e = instances::refit(pts, *elliptic, start.width(), c, nullptr, Intrinsics::free);
        if (e.loss < f.loss) {
          f = std::move(e);
          settle_section(*f.instance, start.normal(), pts, c);
        }
      }
    } else if (sectors_seen(pts, static_cast<const TubeTemplate&>(*start.instance)) < kSectionSectors) {
      // an elliptic section seen only part of the way round (a patch of the wall missing) does
      // not determine its semi-axes and turn: it is carried as predicted, the pose refitted
      WarmStart held;
      f = instances::refit(pts, *start.instance, start.width(), c, &held, Intrinsics::held);
    } else {
      f = instances::refit(pts, *start.instance, start.width(), c, warm, mode);
      settle_section(*f.instance, start.normal(), pts, c);
    }
    return f;
  }

  // A tube must be seen at least kStartSectors twelfths of the way round at its start: a plane's
  // points lie on one side of any circle fitted to them (such a track ends at the gate, one step
  // long); and the points about it must be mostly its wall (`on_wall_share`: not a sphere's).
  std::string not_at_start(const PointSetDistance& data, const TrackStep& first, double slab) const override {
    const int sectors =
        sectors_seen(region(data, first, slab, 1.6), static_cast<const TubeTemplate&>(*first.instance), slab);
    const double share = sectors >= kStartSectors ? on_wall_share(data, first) : 1.0;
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
    return text;
  }

  // A loft: each semi-axis carried on at its rate over the last steps (the least-squares slope
  // of its logarithm over up to 5 steps, at most 10% a step), as the pose is; a round section
  // by the rate of its mean radius, so that it stays round (a round and an elliptic section are
  // refitted differently).
  void carry_on(FeatureTemplate& predicted, const std::vector<TrackStep>& so_far) const override {
    auto& tube = static_cast<TubeTemplate&>(predicted);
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
    if (m < 3) return;
    TubeParams& p = tube.params;
    if (p.radius_u == p.radius_v) {
      p.radius_u = p.radius_v = p.radius_u * rate([](const TubeParams& q) { return q.radius(); });
    } else {
      const double fu = rate([](const TubeParams&q) { return q.radius_u; }),
                   fv = rate([](const TubeParams&q) { return q.radius_v; });
      p.radius_u *= fu, p.radius_v *= fv;
      canonicalize(p);
    }
  }

  // A section that changed by more than kSectionChange from the one two local radii back (or
  // longer than kMaxAspect) is not the tube's: at a crossing an ellipse takes in the other
  // branch's wall, a step at a time.
  bool departs(const FeatureTemplate& fitted, const FeatureTemplate& earlier) const override {
    const TubeParams& was = static_cast<const TubeTemplate&>(earlier).params;
    const TubeParams& now = static_cast<const TubeTemplate&>(fitted).params;
    return std::abs(std::log(now.radius_u / was.radius_u)) > kSectionChange ||
           std::abs(std::log(now.radius_v / was.radius_v)) > kSectionChange ||
           !(now.radius_u <= kMaxAspect * now.radius_v);
  }

  // Such a step is refitted round from a circle of the predicted section's mean radius, as a
  // round tube's is (a crossing is then gone straight through, and where a vessel widens into
  // its trunk the circle follows it); so is an elliptic section that fails the gate.
  std::shared_ptr<FeatureTemplate> simpler(const FeatureTemplate& predicted) const override {
    auto round = std::make_shared<TubeTemplate>(static_cast<const TubeTemplate&>(predicted));
    round->params.radius_u = round->params.radius_v = round->params.radius();
    return round;
  }

  // A tube's edits (deform.h): its points rebuilt about the edited path from their coordinates
  // about the old one.
  std::vector<Vec3> deform(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                           const DeformOptions& o, const std::vector<Vec3>& normals) const override {
    const bool with_normals = !normals.empty();
    bool round = true;
    for (const TrackStep& s : track.steps) round = round && s.instance && s.instance->kind().turns_freely(*s.instance);
    const Path old = path_of(track_path(track, 16), round);
    // The edits, in order, on a copy of the path; the points are rebuilt around it, so their
    // cross-sections keep their shape (round, or the fitted ellipses, scaled by the edits). On an open path the radius
    // and the wave fade in over the first and last `end_band` radii, so that the tube's ends stay where they were (a
    // tube that runs on into data not tracked meets it without a step); straightening moves the whole tube.
    Path now = old;
    bool closed = old.closed;
    const std::vector<double> end_weight =
        old.closed ? std::vector<double>(old.c.size(), 1.0) : old.end_weights(old.r, o.end_band);
    for (const Edit& e : edits) {
      if (e.kind == Edit::Kind::scale) {
        // radius_u, radius_v, or radius (both)
        const std::map<std::string, double> f = scale_factors({e}, tube_kind());
        const double fu = f.at("radius_u"), fv = f.at("radius_v");
        for (std::size_t i = 0; i < now.r.size(); ++i) {
          now.ru[i] *= 1 + (fu - 1) * end_weight[i];
          now.rv[i] *= 1 + (fv - 1) * end_weight[i];
          now.r[i] = 0.5 * (now.ru[i] + now.rv[i]);
        }
      } else if (e.kind == Edit::Kind::wave) {
        check_wave(e);
        // a closed path takes a whole number of waves around, or it would not close
        double lambda = e.wavelength;
        if (closed) lambda = now.length() / std::max(1.0, std::round(now.length() / e.wavelength));
        for (std::size_t i = 0; i < now.c.size(); ++i)
          now.c[i] += end_weight[i] * e.amplitude * std::sin(2 * M_PI * now.arc[i] / lambda) * now.frame[i].normal;
        reframe(now, closed);
      } else {
        // unrolled along the first tangent, the frames carried along unturned; a closed path opens at its seam
        const CurveFrame f0 = now.frame.front();
        for (std::size_t i = 1; i < now.c.size(); ++i) now.c[i] = now.c[0] + now.arc[i] * f0.tangent;
        for (CurveFrame& f : now.frame) f = f0;
        closed = false;
        now.update_arc();
      }
    }

    // the old path's samples, to find the segments near a point
    const PointSetDistance samples = samples_of(old.c);
    double r_max = 0, segment_max = 0;
    for (std::size_t i = 0; i < old.segments(); ++i) {
      r_max = std::max(r_max, old.ru[i]);
      segment_max = std::max(segment_max, (old.c[i + 1] - old.c[i]).norm());
    }
    const double reach = 2.2 * r_max + segment_max;

    std::vector<Vec3> out(points);
    for (std::size_t k = 0; k < out.size(); ++k) {
      if ((k & 4095) == 0) throw_if_stop_requested();
      Vec3& p = out[k];
      // the segment whose wall the point fits best (where the path meets itself, the point's own
      // branch; with normals, also the one it faces away from)
      TubeCoordinates best;
      double best_score = std::numeric_limits<double>::infinity();
      for (std::size_t j : samples.within(p, reach)) {
        for (std::size_t i : {j == 0 ? std::size_t(0) : j - 1, j}) {
          if (i >= old.segments()) continue;
          const Vec3 a = old.c[i], d = old.c[i + 1] - a;
          const double f = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
          const Vec3 foot = a + f * d;
          const double r = old.at(old.r, i, f), ru = old.at(old.ru, i, f), rv = old.at(old.rv, i, f);
          Vec3 t, n, b;
          old.frame_at(i, f, t, n, b);
          const Vec3 q = p - foot;
          const double along = q.dot(t);
          const Vec3 across = q - along * t;
          const double x = q.dot(n) / ru, y = q.dot(b) / rv;
          // (for a round tube |across| - r: the distance to the wall)
          double score = r * std::abs(std::hypot(x, y) - 1) + std::abs(along);
          if (with_normals && across.norm() > 0) score += r * (1 - std::abs(normals[k].dot(across) / across.norm()));
          if (score < best_score) {
            best_score = score;
            best = {true, i, f, along, x, y};
          }
        }
      }
      if (!best.inside) continue;
      const auto r_old = [&](const TubeCoordinates& c) {
        return (1 - c.f) * old.r[c.segment] + c.f * old.r[c.segment + 1];
      };
      const double rel = std::hypot(best.x, best.y);
      // the tube's region: within 1.6 local radii of the path, fading out by 2.2; beyond an open
      // path's ends (where the data runs on past the last instance's center), a radius past them,
      // fading out by two
      const double w = smoothstep((2.2 - rel) / 0.6) * smoothstep(2 - std::abs(best.along) / r_old(best));
      if (w == 0) continue;
      // the point rebuilt from its coordinates on the new path less the same on the old one (where
      // nothing changed, exactly nothing moves: not the round-off of a point taken apart and rebuilt)
      const auto rebuilt = [&](const Path& path) {
        Vec3 t, n, b;
        path.frame_at(best.segment, best.f, t, n, b);
        const Vec3 foot = (1 - best.f) * path.c[best.segment] + best.f * path.c[best.segment + 1];
        return Vec3(foot + best.along * t + path.at(path.ru, best.segment, best.f) * best.x * n +
                    path.at(path.rv, best.segment, best.f) * best.y * b);
      };
      p += w * (rebuilt(now) - rebuilt(old));
    }
    return out;
  }
};

} // namespace

const ExtendableKind& tube_tracking() {
  static const TubeTracking kind;
  return kind;
}

Track track_tube(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  return extend(TemplateType::tube, data, start, o, source);
}

Track track_tube(const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
                 const std::string& source) {
  return extend(TemplateType::tube, points, start, o, source);
}

} // namespace ffit
