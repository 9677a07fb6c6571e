// The hole of docs/templates.md: its surface, its kind.
//
// Domain coordinates: piece 0 (T^I ring): (s, t) a point S on the patch boundary, w in [0, 1]
// from the rim E (w = 0) to S (w = 1) along the ray o -> S; piece 1 (T^I wall): (s, t) as above,
// w in [0, 1] from the rim down to depth d (inset along the ray by the chamfer); piece 2 (T^O
// disk): (s, t) as above, w in [0, 1] from o (w = 0) to the rim.
#include "ffit/templates/hole.h"
#include "ffit/templates/kind.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include <Eigen/Eigenvalues>

#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/stop.h"
#include "starts.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

// The thresholds of the hole's automatic start (docs/how-it-works.md, "Starts' thresholds"; its
// narrowest and widest start are starts.h's). Each is a property of a sampling or of the
// hole's shape, not of a scan, so none is an option. Squared radii are the hole's elliptic
// radius rho = sqrt((x / a)^2 + (y / b)^2), squared.

// The plate's band about its plane, in noise levels (and a spacing more): a plate's points lie in
// it, a wall's below.
constexpr double kPlateBandNoise = 3;
// The void's grid: cells of kVoidCellSpacings point spacings (about one point of a random
// sampling a cell: its median spacing is 0.47 / sqrt(density), so a cell holds 1.4), from
// kMinVoidCells to kMaxVoidCells a side; a cell is occupied with kOccupied points or more (a lone
// stray point does not close a hole).
constexpr double kVoidCellSpacings = 2.5;
constexpr int kMinVoidCells = 4;
constexpr int kMaxVoidCells = 200;
constexpr int kOccupied = 2;
// A center is an empty cell at least kMinVoidCellsOff cells from any occupied one whose rays, in
// kEnclosureRays directions, meet data before the patch's border in kEnclosedRays or more: the
// void is enclosed even with a missing sector beside it.
constexpr int kMinVoidCellsOff = 2;
constexpr int kEnclosureRays = 16;
constexpr int kEnclosedRays = 12;
// The rim: where kRimRays rays from the center meet data, marched in steps of kRayStep cells (at
// least kMinRimHits of them, or there is no enclosed void), recast from their mean kRimRounds times.
constexpr int kRimRays = 32;
constexpr double kRayStep = 0.5;
constexpr std::size_t kMinRimHits = 8;
constexpr int kRimRounds = 3;
// The radius of the start where no void is enclosed, as a share of the patch's smaller side.
constexpr double kNoVoidRadius = 0.05;
// The wall's side on a bare point set: a wall of at least kMinWallPoints points off the plate,
// kWallCrowding times as dense in the ring kInnerRho2 < rho^2 < kRingRho2 (0.4 < rho < 1.2) as
// inside kInnerRho2 (which a bore under a chamfer of half the minor radius leaves empty), and
// kWallSideRatio times the points on the other side, turns the normal away from it.
constexpr std::size_t kMinWallPoints = 10;
constexpr double kWallCrowding = 4;
constexpr double kInnerRho2 = 0.16;
constexpr double kRingRho2 = 1.44;
constexpr double kWallSideRatio = 2;
// A wall below the plate: the points below it within kBelowRho2, crowded at the rim (kRimCrowding
// times as dense in kRimRho2 < rho^2 < kRingRho2, 0.8 < rho < 1.2, as inside kInsideRho2, rho <
// 0.7); its depth their kDepthQuantile quantile, within kMaxDepth half patches (the depth's map
// reaches two: inside it).
constexpr double kBelowRho2 = 1.5;
constexpr double kRimCrowding = 2;
constexpr double kRimRho2 = 0.64;
constexpr double kInsideRho2 = 0.49;
constexpr double kDepthQuantile = 0.95;
constexpr double kMaxDepth = 1.8;

// (on its base: the plate's and disk's points lifted onto the base; the wall's point inset along
// the ray lifted too, then lowered along the normal, so that the wall is the plane's sheared along
// the normal, the surface hole_distance measures)
template <class T, class Q>
V3<T> hole_point(const Q& q, const FrameT<T>& fr, const Sample& smp, BaseType base) {
  using std::sqrt;
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> S = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  V3<T> dir = S - p.o;
  dir /= sqrt(dir.squaredNorm());
  const T du = dir.dot(p.u) / q[6], dv = dir.dot(p.v) / q[7];
  const T rim = T(1) / sqrt(du * du + dv * dv); // polar radius of the ellipse along dir
  const V3<T> E = p.o + rim * dir;
  switch (smp.piece) {
    case 0:
      return on_base<T>(base, q, 10, p, V3<T>(E + T(smp.w) * (S - E)));
    case 1: { // the wall at depth t below the rim: the rim inset along the ray by min(t, chamfer)
      const T t = T(smp.w) * q[8];
      const T inset = value_of(t) < value_of(q[9]) ? t : T(q[9]);
      return on_base<T>(base, q, 10, p, V3<T>(E - inset * dir)) - t * p.n;
    }
    default:
      return on_base<T>(base, q, 10, p, V3<T>(p.o + (T(smp.w) * rim) * dir));
  }
}

// Unsigned: the plate z = 0 outside the ellipse; inside it the rim (and the wall down to depth).
// In the plane of the point's ray from the center, with s its offset from the rim along the ray
// (> 0 over the plate) and z its height, the wall is the polyline (0, 0) - (-c, -c) - (-c, -d),
// c the chamfer (at most the depth): a 45-degree chamfer, then the bore.
// On a curved base the point's height is taken above the base, z - z_B(x, y), and the plate's
// distance is that height over sqrt(1 + |grad z_B|^2) (exact to first order; the wall is along
// the normal, so its horizontal distance is as on a plane). q: the intrinsics, then the base's.
// (`plate`, if given: set where the answer is the plate's, |z| / slope.)
template <class T, class Q>
T hole_distance(const V3<T>& at, const Q& q, BaseType base, bool* plate = nullptr) {
  using std::sqrt;
  const T a = q[0], b = q[1], depth = q[2];
  const T chamfer = value_of(q[3]) < value_of(depth) ? T(q[3]) : depth;
  V3<T> l = at;
  T slope = T(1);
  if (base != BaseType::plane) {
    T f, fx, fy;
    base_field<T>(base, T(q[4]), T(q[5]), T(q[6]), l.x(), l.y(), f, fx, fy);
    l.z() -= f;
    slope = sqrt(T(1) + fx * fx + fy * fy);
  }
  const T x = l.x() / a, y = l.y() / b;
  const T r2 = x * x + y * y;
  const T rho = sqrt(r2 + T(1e-300));
  // horizontal offset from the rim along the ray from the center (to first order a distance)
  const T horizontal = sqrt(l.x() * l.x() + l.y() * l.y() + T(1e-300)) * (T(1) - T(1) / rho);
  // over the plate, the wall (bore and chamfer, inside the rim) is at least `horizontal` away: a
  // point nearer the plate than that (by more than rounding) is the plate's without the wall's
  // distance (the same answer as below; most points of a region)
  const bool over_plate = value_of(r2) >= 1.0;
  T up; // (over the plate: its distance)
  if (over_plate) {
    up = (l.z() < T(0) ? -l.z() : l.z()) / slope;
    if (value_of(chamfer) >= 0 && value_of(horizontal) > (1 + 1e-9) * value_of(up)) {
      if (plate) *plate = true;
      return up;
    }
  }
  // the bore: the vertical segment s = -c, z in [-d, -c]
  const T ds = horizontal + chamfer;
  const T dz_wall = value_of(l.z()) > -value_of(chamfer) ? l.z() + chamfer
                                                         : (value_of(l.z()) < -value_of(depth) ? l.z() + depth : T(0));
  T to_wall = sqrt(ds * ds + dz_wall * dz_wall + T(1e-300));
  if (value_of(chamfer) > 0) { // the chamfer: the segment from (0, 0) along (-1, -1) / sqrt 2 for sqrt 2 c
    const T along = -(horizontal + l.z()) / T(M_SQRT2);
    const T at =
        value_of(along) < 0 ? T(0) : (value_of(along) > M_SQRT2 * value_of(chamfer) ? T(M_SQRT2) * chamfer : along);
    const T ex = horizontal + at / T(M_SQRT2), ez = l.z() + at / T(M_SQRT2);
    const T to_chamfer = sqrt(ex * ex + ez * ez + T(1e-300));
    if (value_of(to_chamfer) < value_of(to_wall)) to_wall = to_chamfer;
  }
  if (over_plate) { // the plate, or the wall for points below it
    if (value_of(to_wall) < value_of(up)) return to_wall;
    if (plate) *plate = true;
    return up;
  }
  return to_wall;
}

// hole_distance's plate answer on a curved base, |z - z_B| / sqrt(1 + |grad z_B|^2), in 6 dual
// directions (l, the base's entries q[4..6]) instead of 3 + 7: the same operations on the same
// numbers. The value; its derivatives in l into `gl`, in the base's entries into `gb[0..2]`.
template <class Q>
double plate_distance(BaseType base, const Q& q, const Vec3& at, Vec3& gl, double* gb) {
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 6, 1>>;
  V3<AD> l(AD(at.x(), 6, 0), AD(at.y(), 6, 1), AD(at.z(), 6, 2));
  AD f, fx, fy;
  base_field<AD>(base, AD(q[4], 6, 3), AD(q[5], 6, 4), AD(q[6], 6, 5), l.x(), l.y(), f, fx, fy);
  l.z() -= f;
  const AD slope = sqrt(AD(1) + fx * fx + fy * fy);
  const AD up = (l.z() < AD(0) ? -l.z() : l.z()) / slope;
  gl = up.derivatives().head<3>();
  for (int k = 0; k < 3; ++k) gb[k] = up.derivatives()[3 + k];
  return up.value();
}

} // namespace

std::vector<std::string> HoleTemplate::parameter_names() const {
  return with_pose_names({"radius_u", "radius_v", "depth", "chamfer"}, base);
}
Eigen::VectorXd HoleTemplate::parameters() const {
  return pack(params.pose, {params.radius_u, params.radius_v, params.depth, params.chamfer}, base);
}
void HoleTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 10, "hole", base);
  params.radius_u = q[6], params.radius_v = q[7], params.depth = q[8], params.chamfer = q[9];
}
namespace surface {

template <>
struct Shape<HoleTemplate> {
  static constexpr int size = 10;
  template <class T, class Q>
  static V3<T> point(const Q& q, const FrameT<T>& frame, const Sample& s, BaseType base) {
    return hole_point<T>(q, frame, s, base);
  }
  template <class T, class Q>
  static T distance(const V3<T>& l, const Q& q, BaseType base) {
    return hole_distance<T>(l, q, base);
  }
  template <class Q, class G>
  static bool alone(BaseType type, const Vec3& l, const Q& q, double& value, Vec3& gl, G& gq) {
    // over the plate nearer it than the wall: on a plane |z| (its slope 1), on a curved base the
    // plate's distance in the base's entries alone
    if (type != BaseType::plane) {
      if constexpr (on_curved_base<4, decltype(gq)>) {
        bool plate = false;
        hole_distance<double>(l, q, type, &plate);
        if (!plate) return false;
        value = plate_distance(type, q, l, gl, gq.data() + 4);
        return true;
      }
      return false;
    }
    // first without a root: the offset from the rim along the ray, |l_xy| (1 - 1 / rho), is at
    // least min(a, b) (rho - 1) >= min(a, b) 2 (rho^2 - 1) / (rho^2 + 3) (rho <= (rho^2 + 1) / 2),
    // and the wall lies beyond it (hole_distance). Near the rim the bound is tight, and
    // hole_distance's 1 - 1 / rho errs by about 4e-16 / (rho^2 - 1) relatively: beyond
    // rho^2 - 1 = 1e-6 that is far below the 1e-6 margin (at 1e-12 a point could take the
    // plate where hole_distance takes the wall); nearer points are left to hole_distance
    const double a = q[0], b = q[1], chamfer = q[3] < q[2] ? q[3] : q[2], m = std::min(a, b);
    const double x = l.x() / a, y = l.y() / b, r2 = x * x + y * y;
    const double up = l.z() < 0 ? -l.z() : l.z();
    if (chamfer >= 0 && m > 0 && r2 > 1 + 1e-6 && 2 * m * (r2 - 1) > (1 + 1e-6) * up * (r2 + 3)) {
      value = up / 1.0;
      gl.z() = l.z() < 0 ? -1.0 : 1.0;
      return true;
    }
    bool plate = false;
    value = hole_distance<double>(l, q, type, &plate);
    if (!plate) return false;
    gl.z() = l.z() < 0 ? -1.0 : 1.0;
    return true;
  }
};

} // namespace surface

template class PatchTemplate<HoleTemplate, HoleParams>;

Layout HoleTemplate::layout(int n) const {
  check_density(n);
  // The patch boundary walked counter-clockwise (in s, t) with n samples per side, corners shared.
  const double X = patch.length_x / 2, Y = patch.length_y / 2;
  std::vector<std::pair<double, double>> boundary;
  const double corners[5][2] = {{X, -Y}, {X, Y}, {-X, Y}, {-X, -Y}, {X, -Y}};
  for (int side = 0; side < 4; ++side)
    for (int i = 0; i < n - 1; ++i) {
      const double f = static_cast<double>(i) / (n - 1);
      boundary.emplace_back(corners[side][0] + f * (corners[side + 1][0] - corners[side][0]),
                            corners[side][1] + f * (corners[side + 1][1] - corners[side][1]));
    }
  // Rings graded towards the rim, where the hole's boundary is.
  std::vector<double> w(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) w[j] = std::pow(static_cast<double>(j) / (n - 1), 1.5);
  Layout layout;
  add_rings(layout.inner, 0, boundary, w, false, false);
  if (params.depth > 0) {
    // The wall shares the rim: its row 0 would duplicate ring row 0, so it starts at row 1 and
    // its first faces are stitched to the ring's rim.
    PartLayout wall;
    std::vector<double> down(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) down[j] = static_cast<double>(j) / (n - 1);
    add_rings(wall, 1, boundary, down, false, true);
    const auto K = static_cast<std::uint32_t>(boundary.size());
    const auto offset = static_cast<std::uint32_t>(layout.inner.samples.size()) - K; // ring rows 1.. start here
    for (std::size_t i = K; i < wall.samples.size(); ++i) layout.inner.samples.push_back(wall.samples[i]);
    for (Face f : wall.faces) {
      for (std::uint32_t& v : f) v = v < K ? v : v + offset;
      layout.inner.faces.push_back(f);
    }
  }
  std::vector<double> out(static_cast<std::size_t>(n));
  for (int j = 0; j < n; ++j) out[j] = static_cast<double>(j) / (n - 1);
  add_rings(layout.outer, 2, boundary, out, true, false);
  return layout;
}

// ---- the kind ---------------------------------------------------------------------------------

namespace {

// The forward direction's correction for the sampling gap at a hole's rim (the reverse one fits the
// rim itself, see refine_rim), in median nearest-neighbour spacings (measured on the
// generated suite: fitted radii exceeded the truth by 0.5 to 1 spacing).
constexpr double hole_gap_spacings = 0.6;

// Beyond this distance from the data a T^O sample counts as fully void; nearer, in proportion.
// (Counting nothing as void within a spacing of the data, where a sampled plate leaves gaps,
// shrank the fitted holes by 10-16%, worse than the +2-6% this way: measured on the suite.)
double void_full(const Region& region) { return 3 * region.noise + 2 * region.spacing; }

// The reverse void term's weight against the loss's scale c (chosen on the generated suite when
// the Welsch loss came in: at 0.25 the worst hole radius was 2.6% off, at 0.5 one hole came out
// 20% too large, at 1 the disk outgrew the hole).
constexpr double void_weight = 0.25;

// The void term of a hole, with the penalty that keeps its disk on the void the start found.
// Reverse objective: `void_weight * c * area(T^O) / area(patch) * mean v(D)` with
// `v(D) = min(D / void_full, 1)`, D the distance of a T^O sample to the data: the share of the
// disk that is void, in the units of the reverse term and bounded by half of what the points the
// disk displaces could cost there (so the disk cannot buy its way off the data). It grows to first
// order only while the disk is inside the hole. Forward objective: the paper's M(T^O, R),
// distances capped at the minor radius b. The objective subtracts lambda times it.
class VoidTerm final : public ObjectiveTerm {
 public:
  VoidTerm(const StageContext& context, const HoleTemplate& start) : c_(context) {
    // T^O needs fewer samples than T^I: its term is a mean over a flat disk
    outer_ = start.layout(std::min(context.density, 12)).outer;
    weights_ = part_weights(start, outer_);
    patch_area_ = context.region.patch.length_x * context.region.patch.length_y;
    start_radius_ = start.params.radius_u;
  }

  void add_to(const FeatureTemplate& t, const Eigen::VectorXd& q, double& f, Eigen::VectorXd& gq) override {
    Eigen::VectorXd gv = Eigen::VectorXd::Zero(q.size());
    const double v = void_value(t, q, gv, c_.direction == Direction::reverse);
    f -= c_.lambda * v;
    gq -= c_.lambda * gv;
    // The void the start found is the hole: a penalty (negligible within one start radius)
    // keeps the disk from wandering to the void beyond the data's edge.
    const double r2 = (q[0] * q[0] + q[1] * q[1]) / (start_radius_ * start_radius_);
    f += 0.1 * c_.scale * r2 * r2;
    gq[0] += 0.4 * c_.scale * r2 * q[0] / (start_radius_ * start_radius_);
    gq[1] += 0.4 * c_.scale * r2 * q[1] / (start_radius_ * start_radius_);
  }

 private:
  double void_value(const FeatureTemplate& t, const Eigen::VectorXd& q, Eigen::VectorXd& g, bool reverse) {
    // (forward: the cap is the minor radius, whichever of q[6], q[7] it is during the fit: capped
    // at q[7] alone, a fit with q[6] -> 0 kept a disk's reward from a slit whose samples pile up
    // at the void's deepest point)
    const int minor = q[6] < q[7] ? 6 : 7;
    // (and no larger than T^I's own cap, the stage's robust scale: a T^O flown off the data, or
    // shrunk to its void's deepest point, gains no more than T^I loses)
    const bool b_caps = q[minor] < c_.scale;
    const double b = b_caps ? q[minor] : c_.scale;
    const double tau = reverse ? void_full(c_.region) : b;
    double m = 0;
    Eigen::VectorXd gm = Eigen::VectorXd::Zero(q.size());
    // The samples' points first, their nearest data points, then the Jacobians of those nearer
    // the data than the cap alone (a sample beyond it adds a constant; most of a disk that fits
    // its hole lies there). A sample whose distance when last asked exceeds the cap by more than
    // it has moved since is still beyond the cap (the triangle inequality): it is not asked again.
    t.points(outer_.samples, points_);
    closest_.resize(points_.size());
    if (asked_at_.size() != points_.size())
      asked_at_.assign(points_.size(), Vec3::Constant(std::numeric_limits<double>::quiet_NaN()));
    asked_.resize(points_.size());
    near_.clear();
    for (std::size_t i = 0; i < points_.size(); ++i) {
      if (tau > 0 && asked_[i].distance - (points_[i] - asked_at_[i]).norm() >= tau) { // (NaN the first time: asked)
        closest_[i].distance = tau;
        continue;
      }
      closest_[i] = asked_[i] = c_.closest(points_[i]);
      asked_at_[i] = points_[i];
      if (closest_[i].distance > 0 && closest_[i].distance < tau) near_.push_back(outer_.samples[i]);
    }
    t.points(near_, near_points_, jacobians_);
    Eigen::Index next = 0;
    for (std::size_t i = 0; i < outer_.samples.size(); ++i) {
      const Vec3& p = points_[i];
      const Closest& c = closest_[i];
      const double w = weights_[i];
      if (c.distance <= 0) continue;
      if (c.distance < tau) {
        const auto J = jacobians_.middleRows<3>(3 * next++);
        m += w * c.distance;
        gm += w * J.transpose() * ((p - c.point) / c.distance);
      } else {
        m += w * tau;
        if (!reverse && b_caps) gm[minor] += w; // the cap is the minor radius itself
      }
    }
    if (!reverse) {
      g = gm;
      return m;
    }
    const double k = void_weight * c_.scale * M_PI / (patch_area_ * tau);
    const double area = q[6] * q[7];
    g = k * area * gm;
    g[6] += k * q[7] * m;
    g[7] += k * q[6] * m;
    return k * area * m;
  }

  StageContext c_;
  PartLayout outer_;
  std::vector<double> weights_;
  std::vector<Vec3> points_;     // T^O's samples at the current parameters (reused)
  std::vector<Closest> closest_; // their nearest data points (a distance of at least the cap: capped)
  std::vector<Closest> asked_;   // each sample's answer when last asked, and where it was then
  std::vector<Vec3> asked_at_;
  std::vector<Sample> near_; // the samples nearer the data than the cap
  std::vector<Vec3> near_points_;
  Eigen::MatrixXd jacobians_; // and their 3 x P Jacobians, stacked
  double patch_area_ = 1;
  double start_radius_ = 1;
};

// ---- a hole's rim: the largest ellipse that the plate's points leave empty -----------------------

// The plate's points are a uniform sample of the plate: the likelihood of a rim is that of no
// point inside it, and grows with the area it frees, so the best rim is the largest ellipse the
// points leave empty (the maximum-likelihood boundary of a uniformly sampled region). Softly, in
// the plane of the fitted hole: `F = -density * area + sum cost(s_i)`, s_i how far point i lies
// inside the ellipse (Sampson's distance), `cost` a softplus of s_i / tau (tau a twentieth of a
// spacing) bounded at `rim_point_cost` points' worth of area, minimized by BFGS over center,
// angle and both radii. The bound lets the rim pass a point that holds back more than that much
// area: an outlier inside the hole not flagged as isolated (unbounded, one such point cost a
// degraded hole 10%); it also lets the rim pass the odd plate point where the sampling is
// sparse, which offsets the empty ellipse's inward bias (measured on the 8,000-point suite when
// chosen: mean radius error +0.6%, worst 2.7%; adding the theoretical gap of
// k / (density * perimeter) for k = 1..5 fitted parameters made the mean worse, +0.7% to +1.3%).
// Only the plate's points count.
constexpr double rim_point_cost = 10;

// The rim's standard errors in units of 1 / (lambda S) (see `boundary_variances`): the gap is
// exponential, its mean and its deviation both 1 / (lambda S), so its root-mean-square error,
// which the interval must cover (the rim overshoots: a bias, not only scatter), is sqrt(2) of
// them. Measured over 30 seeds each (tests/test_trust.cpp, "experiment"): the root-mean-square
// errors of the radii came within 0.6 to 1.6 times this over aspect ratios 1 to 2.7 and 4,000 to
// 16,000 points; a circle's two radii are the larger and the smaller of two (a >= b), so its
// radius_u errs high and its radius_v low.
constexpr double rim_error_factor = 1.4142135623730951;

std::optional<Refinement> refine_rim(const Region& region, HoleTemplate& hole) {
  const auto t0 = std::chrono::steady_clock::now();
  Refinement out;
  bool done = false;
  const HoleParams start = hole.params;
  const double band = 3 * region.noise + region.spacing;
  const double tau = 0.05 * region.spacing;
  // Below a walled hole's plate the band holds the wall's top, a strip of points about the rim
  // that the empty ellipse shrinks to leave out (3 to 7% at noise 0.25 to 0.5% of a 16 x 16
  // patch): there only the plate's points no more than a quarter of a noise level below it (three
  // in five; their density is counted the same way), or a tenth of a spacing where that is less
  // (on a CAD mesh, with none below it, the plate's side of the fit's tilt of 1e-5 was half the
  // plate, and the rims of polygonal holes came out up to 3.6% small). A quarter: at a whole
  // noise level the wall's top still narrowed the rim by 3 to 6%, at none the tilt cut the plate.
  const bool walled = hole.params.depth > 0;
  const double floor_below = std::max(0.25 * region.noise, 0.1 * region.spacing);
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 5, 1>>;
  HoleParams current = start;
  Base base = hole.base;
  // Rounds: the plate's points within twice the current ellipse, the ellipse they leave empty;
  // again from there while it moves (a fit that ended a third of the minor radius off the
  // hole's center needed three).
  for (int round = 0; round < 4; ++round) {
    const double a0 = current.radius_u, b0 = current.radius_v;
    std::vector<Eigen::Vector2d> near;
    std::size_t annulus = 0; // points with rho in [1, 1.6]: the plate's density
    for (std::size_t i = 0; i < region.points.size(); ++i) {
      if (region.outlier[i]) continue;
      const Vec3 l = current.pose.to_local(region.points[i]);
      const double z = above_base(base, l);
      if (std::abs(z) > band || (walled && z < -floor_below)) continue;
      const double rho = std::sqrt(std::pow(l.x() / a0, 2) + std::pow(l.y() / b0, 2));
      if (rho >= 1.0 && rho <= 1.6) ++annulus;
      if (rho <= 2.0) near.emplace_back(l.x(), l.y());
    }
    if (annulus < 20) break;
    const double density = static_cast<double>(annulus) / (M_PI * a0 * b0 * (1.6 * 1.6 - 1));
    // x = (center x / b0, center y / b0, angle, log a, log b), relative to the current ellipse's
    // frame; F in units of the points the current ellipse would hold (both for conditioning)
    const double unit = density * M_PI * a0 * b0;
    const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
      const AD cx = AD(x[0], 5, 0) * b0, cy = AD(x[1], 5, 1) * b0, th(x[2], 5, 2), la(x[3], 5, 3), lb(x[4], 5, 4);
      const AD a = exp(la), b = exp(lb), c = cos(th), s = sin(th);
      AD F = -density * M_PI * a * b;
      for (const Eigen::Vector2d& p : near) {
        const AD dx = p.x() - cx, dy = p.y() - cy;
        const AD u = c * dx + s * dy, v = c * dy - s * dx;
        const AD e = (u * u) / (a * a) + (v * v) / (b * b) - 1.0;
        const AD gn = 2.0 * sqrt((u * u) / (a * a * a * a) + (v * v) / (b * b * b * b) + 1e-300);
        const AD inside = -e / gn / tau;    // > 0 inside the ellipse, in units of tau
        if (inside.value() < -40) continue; // costs nothing
        // softplus, bounded at rim_point_cost points
        const AD soft = inside.value() > 30 ? AD(inside) : AD(log(1.0 + exp(inside)));
        const AD bounded = rim_point_cost * (1.0 - exp(-soft / rim_point_cost));
        F += bounded;
      }
      g = F.derivatives() / unit;
      return F.value() / unit;
    };
    Eigen::VectorXd x0(5);
    x0 << 0, 0, 0, std::log(a0), std::log(b0);
    BfgsOptions bo;
    bo.max_iterations = 100;
    bo.gradient_tolerance = 1e-9;
    bo.f_tolerance = 1e-12;
    const BfgsResult r = bfgs_minimize(f, x0, bo);
    if (r.status == BfgsStatus::non_finite) break;
    const Vec3 u = current.pose.axis(), v = current.pose.v();
    const double c = std::cos(r.x[2]), s = std::sin(r.x[2]);
    HoleParams next = current;
    // (on a curved base the center moves on the base and the base stays where it is: a turn of
    // the axis by 1 degree turned a pipe's cylinder with it, 0.036 at the patch's corners)
    next.pose = move_on_base(current.pose, base, b0 * r.x[0], b0 * r.x[1], c * u + s * v);
    next.radius_u = std::exp(r.x[3]), next.radius_v = std::exp(r.x[4]);
    const double moved = b0 * std::hypot(r.x[0], r.x[1]) + std::abs(next.radius_u - a0) + std::abs(next.radius_v - b0);
    current = next;
    done = true;
    out.points = near.size();
    out.objective = r.f * unit;
    out.iterations += r.iterations;
    out.evaluations += r.evaluations;
    out.status = r.status;
    if (moved < 0.1 * region.spacing) break;
  }
  // a rim that wandered off the fit (beyond half its radii) or out of the patch (docs/templates.md:
  // radii below L/2) is not a refinement of it
  const Vec3 shift = current.pose.center - start.pose.center;
  const double bound = patch_size(region.patch) / 2;
  if (!done || !(std::abs(current.radius_u / start.radius_u - 1) < 0.5 &&
                 std::abs(current.radius_v / start.radius_v - 1) < 0.5 && shift.norm() < 0.6 * start.radius_v &&
                 std::max(current.radius_u, current.radius_v) < bound))
    return std::nullopt;
  hole.params = current;
  hole.base = base;
  out.name = "rim";
  out.robust_scale = tau;
  out.time_s = seconds_since(t0);
  return out;
}

// ---- a hole's wall and chamfer: measured from the wall once the rim is fitted -------------------

// The wall's candidates: points below the plate's band (down to 1.8 L/2, as a start's depth),
// inset from the rim along their ray by less than half the minor radius plus `beyond` and
// outset by less than twice the band plus `beyond`; with their depth t, inset and direction (one
// of 16 about the center).
struct WallPoint {
  double t, inset;
  int sector;
};
std::vector<WallPoint> wall_candidates(const Region& region, const HoleTemplate& hole, double band, double beyond) {
  const HoleParams& h = hole.params;
  const double deepest = 1.8 * patch_size(hole.patch) / 2;
  std::vector<WallPoint> out;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i]) continue;
    const Vec3 l = h.pose.to_local(region.points[i]);
    const double t = -above_base(hole.base, l);
    if (t < band || t > deepest) continue;
    const double r = std::hypot(l.x(), l.y()), rho = std::hypot(l.x() / h.radius_u, l.y() / h.radius_v);
    if (!(rho > 0.2)) continue;
    const double inset = r * (1 / rho - 1);
    const int sector = std::clamp(static_cast<int>((std::atan2(l.y(), l.x()) + M_PI) / (2 * M_PI) * 16), 0, 15);
    if (inset > -2 * band - beyond && inset < h.radius_v / 2 + beyond) out.push_back({t, inset, sector});
  }
  return out;
}

// The wall a hole's profile (its chamfer, inset `offset` from its rim) explains: the depths of the
// candidates within the band of it, sorted, up to the first gap of three spacings (the wall's end;
// a region's boundary, or other faces further down, beyond it), or none where they are no wall all
// round: in fewer than 12 of 16 directions about the center with two points or more (a bump's
// points turned under the plate spread over the inside instead), fewer than 20, or fewer than four
// times as many as in the shells of the same width on either side (a surface, not a slice of a
// cloud: in a box of uniform noise they are as many, and a wall so measured took in 36% of the
// points).
std::vector<double> wall_depths(const Region& region, const HoleTemplate& hole, double offset) {
  const double band = 3 * region.noise + region.spacing;
  const double c = hole.params.chamfer;
  std::vector<double> depths;
  int covered[16] = {0};
  std::size_t beside = 0;
  for (const WallPoint& w : wall_candidates(region, hole, band, 2 * band)) {
    const double off = std::abs(w.inset - offset - std::min(w.t, c));
    if (off < band)
      depths.push_back(w.t), ++covered[w.sector];
    else
      beside += off < 2 * band;
  }
  int around = 0;
  for (int k : covered) around += k >= 2;
  if (depths.size() < 20 || around < 12 || depths.size() < 4 * beside) return {};
  std::sort(depths.begin(), depths.end());
  std::size_t end = 1;
  while (end < depths.size() && depths[end] - depths[end - 1] <= 3 * region.spacing) ++end;
  depths.resize(end);
  return depths.size() >= 20 ? depths : std::vector<double>{};
}

// Measured once the rim is fitted, as the rim is (to where the points end, not to their
// distances: the reverse objective's distances from the data do not grow with a wall longer than
// the data's, and a hole at noise 0.5% of its patch ran its depth to the end of its map).
//
// The chamfer: the wall's points are inset from the fitted rim along their ray by e + min(t, c)
// at depth t, c the chamfer, e the rim's offset (the rim's band holds the top of a chamfer, so a
// chamfered rim comes out inside the true one by about the band). c by a search over a grid of a
// quarter of a spacing up to the wall's depth (at most half the minor radius), e the median for
// each, the cost the residuals' L1 capped at the plate's band (points of other surfaces cost the
// same for every c). A chamfer is measured where it is worth its parameter, by the residuals'
// log-likelihood as Laplace's (n ln of the ratio of the costs above 3 ln n: a mesh's facets leave
// a bore's points 1e-4 to 5e-4 off a circle, so a ratio of costs alone says little; a 24-gon bore
// with a chamfer of 0.0079: 1,700 against 24), and is wider than half the band; the rim then
// moves out by e.
//
// The depth: the end of the wall that profile explains (wall_depths), where there is one; a hole
// whose start found no wall (its start's ellipse is rough, and a region that holds the bore's
// narrower continuation or other faces below the plate fails the start's test of a wall crowded
// at the rim) gets one here. The staged fit keeps depth and chamfer at 0 where the start found
// none (TemplateKind::parameter_map freezes a depth role at 0); the depth's standard error is its
// end's (boundary_variances), the chamfer's the objective's, with the rest.
void refine_wall(const Region& region, HoleTemplate& hole) {
  HoleParams& h = hole.params;
  const double band = 3 * region.noise + region.spacing;
  const std::vector<WallPoint> wall = wall_candidates(region, hole, band, 0);
  if (wall.size() < 20) return;
  double reach = 0;
  for (const WallPoint& w : wall) reach = std::max(reach, w.t);
  const double most = std::min(h.depth > 0 ? h.depth : reach, 0.5 * h.radius_v), step = 0.25 * region.spacing;
  const double ratio = most / step; // (in doubles: a spacing of 0, all points duplicated, makes it inf)
  const int steps = ratio >= 400 ? 400 : ratio >= 1 ? static_cast<int>(ratio) : 1;
  std::vector<double> e(wall.size());
  const auto cost = [&](double c, double& offset) {
    for (std::size_t i = 0; i < wall.size(); ++i) e[i] = wall[i].inset - std::min(wall[i].t, c);
    offset = median(e);
    double sum = 0;
    for (double x : e) sum += std::min(std::abs(x - offset), band);
    return sum;
  };
  double offset = 0, none_offset = 0;
  const double none = h.chamfer > 0 ? 0.0 : cost(0, none_offset);
  double best = none, chamfer = 0, best_offset = none_offset;
  if (!(h.chamfer > 0))
    for (int k = 1; k <= steps; ++k) {
      const double c = most * k / steps, f = cost(c, offset);
      if (f < best) best = f, chamfer = c, best_offset = offset;
    }
  // the residuals as Laplace's: the log-likelihood ratio n ln(none / best), for one parameter more
  const double n = static_cast<double>(wall.size());
  const bool chamfered =
      !(h.chamfer > 0) && (best > 0 ? n * std::log(none / best) > 3 * std::log(n) : none > 0) && chamfer > 0.5 * band;
  HoleTemplate measured = hole;
  if (chamfered) measured.params.chamfer = chamfer;
  const std::vector<double> depths = wall_depths(region, measured, chamfered ? best_offset : none_offset);
  if (depths.empty()) return; // no wall all round: the fit's stands
  h.depth = std::min(depths.back(), 1.8 * patch_size(hole.patch) / 2);
  if (chamfered) {
    h.chamfer = std::min(chamfer, h.depth);
    h.radius_u -= best_offset, h.radius_v -= best_offset;
  }
}

// ---- the automatic start ----------------------------------------------------------------------

// The start: on the plate, the void its points leave, found on a grid of cells a few point
// spacings wide; a wall below the rim; no chamfer (refine_wall measures it).
std::unique_ptr<HoleTemplate> start_hole(const Region& region) {
  const double plate_band = kPlateBandNoise * region.noise + region.spacing; // the plate's points, not its wall's
  const Pose base = starts::flat_plane(region, plate_band);
  const PatchFrame f = patch_frame(region.patch, base);
  const double X = region.patch.length_x / 2, Y = region.patch.length_y / 2;
  const double cell = std::max(kVoidCellSpacings * region.spacing, 1e-3 * patch_size(region.patch));
  const int nx = std::clamp(static_cast<int>(2 * X / cell), kMinVoidCells, kMaxVoidCells),
            ny = std::clamp(static_cast<int>(2 * Y / cell), kMinVoidCells, kMaxVoidCells);
  std::vector<int> count(static_cast<std::size_t>(nx * ny), 0);
  std::vector<double> z(region.points.size());
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = (region.points[i] - base.center).dot(base.normal());
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i] || std::abs(z[i]) > plate_band) continue;
    const Vec3 d = region.points[i] - f.c;
    const int ix = static_cast<int>((d.dot(f.e1) + X) / (2 * X) * nx),
              iy = static_cast<int>((d.dot(f.e2) + Y) / (2 * Y) * ny);
    if (ix >= 0 && ix < nx && iy >= 0 && iy < ny) ++count[static_cast<std::size_t>(iy * nx + ix)];
  }
  // A cell is occupied with two points or more: a lone (outlier) point does not close a hole.
  for (int& c : count) c = c >= kOccupied ? c : 0;
  // The hole's center: the empty cell farthest from any occupied cell whose rays, in 16
  // directions, meet data before the patch border in at least 12 (the void is enclosed, even
  // with a missing sector next to it). Its rim: where 32 rays from it meet data.
  auto occupied = [&](int x, int y) { return count[static_cast<std::size_t>(y * nx + x)] > 0; };
  std::vector<int> dist(count.size(), -1);
  std::vector<int> queue;
  for (int c = 0; c < nx * ny; ++c)
    if (count[static_cast<std::size_t>(c)]) dist[static_cast<std::size_t>(c)] = 0, queue.push_back(c);
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int c = queue[head], cx = c % nx, cy = c / nx;
    const int nb[4][2] = {{cx + 1, cy}, {cx - 1, cy}, {cx, cy + 1}, {cx, cy - 1}};
    for (const auto& n : nb) {
      if (n[0] < 0 || n[1] < 0 || n[0] >= nx || n[1] >= ny) continue;
      const int k = n[1] * nx + n[0];
      if (dist[static_cast<std::size_t>(k)] < 0)
        dist[static_cast<std::size_t>(k)] = dist[static_cast<std::size_t>(c)] + 1, queue.push_back(k);
    }
  }
  // march from (x, y) along angle a: the distance (in cells) to the first occupied cell, or -1 at the border
  auto ray = [&](double x, double y, double a) {
    for (double t = kRayStep;; t += kRayStep) {
      const int ix = static_cast<int>(std::floor(x + t * std::cos(a))),
                iy = static_cast<int>(std::floor(y + t * std::sin(a)));
      if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return -1.0;
      if (occupied(ix, iy)) return t;
    }
  };
  std::vector<int> order;
  for (int c = 0; c < nx * ny; ++c)
    if (dist[static_cast<std::size_t>(c)] >= kMinVoidCellsOff) order.push_back(c);
  std::sort(order.begin(), order.end(),
            [&](int a, int b) { return dist[static_cast<std::size_t>(a)] > dist[static_cast<std::size_t>(b)]; });
  int center = -1;
  for (std::size_t i = 0; i < order.size() && center < 0; ++i) {
    const double x = order[i] % nx + 0.5, y = order[i] / nx + 0.5;
    int hits = 0;
    for (int k = 0; k < kEnclosureRays; ++k) hits += ray(x, y, 2 * M_PI * k / kEnclosureRays) > 0;
    if (hits >= kEnclosedRays) center = order[i];
  }
  auto to_patch = [&](double x, double y) { return Eigen::Vector2d(-X + x * 2 * X / nx, -Y + y * 2 * Y / ny); };
  HoleParams p;
  std::vector<Eigen::Vector2d> rim;
  if (center >= 0) {
    // Rays from an off-center point meet the rim unevenly: recast them from the rim points'
    // mean, which moves toward the ellipse's center (three rounds; a start 0.6 minor radii off
    // the center ended in a wrong minimum).
    double x = center % nx + 0.5, y = center / nx + 0.5;
    for (int round = 0; round < kRimRounds; ++round) {
      std::vector<Eigen::Vector2d> hits;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (int k = 0; k < kRimRays; ++k) {
        const double a = 2 * M_PI * k / kRimRays, t = ray(x, y, a);
        if (t > 0) hits.emplace_back(x + t * std::cos(a), y + t * std::sin(a)), mean += hits.back();
      }
      if (hits.size() < kMinRimHits && !rim.empty()) break;
      rim.clear();
      for (const auto& h : hits) rim.push_back(to_patch(h.x(), h.y()));
      if (hits.size() < kMinRimHits) break;
      mean /= static_cast<double>(hits.size());
      const int ix = static_cast<int>(mean.x()), iy = static_cast<int>(mean.y());
      if (ix < 0 || iy < 0 || ix >= nx || iy >= ny || occupied(ix, iy)) break;
      x = mean.x(), y = mean.y();
    }
  }
  if (rim.size() < kMinRimHits) { // no enclosed void: a small hole at the patch center (the fit will say so)
    p.pose = Pose::from_axes(f.c, base.normal(), f.e1);
    p.radius_u = p.radius_v =
        std::max(starts::kMinWidthSpacings * region.spacing, kNoVoidRadius * patch_size(region.patch));
  } else {
    // an ellipse through the rim points: center and second moments. Rays evenly spread in angle
    // put E[x^2] = a^2 b / (a + b) and E[y^2] = a b^2 / (a + b) along the axes, so
    // a b = E[x^2] + E[y^2] and a / b = E[x^2] / E[y^2]. (Taking E[x^2] = a^2 / 2, as for
    // points evenly spread along the rim, started a hole of aspect 2.5 at aspect 1.4.)
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto& r : rim) m += r;
    m /= static_cast<double>(rim.size());
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (const auto& r : rim) C += (r - m) * (r - m).transpose();
    C /= static_cast<double>(rim.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    const Vec3 axis = es.eigenvectors()(0, 1) * f.e1 + es.eigenvectors()(1, 1) * f.e2;
    p.pose = Pose::from_axes(f.c + m.x() * f.e1 + m.y() * f.e2, base.normal(), axis);
    const double ex = es.eigenvalues()(1), ey = std::max(es.eigenvalues()(0), 1e-12 * ex + 1e-300);
    p.radius_u = std::sqrt((ex + ey) * ex / ey);
    p.radius_v = std::sqrt((ex + ey) * ey / ex);
  }
  // The wall's side: docs/templates.md's wall runs along -n. A bare point set's base normal has the
  // sign its principal axes gave it, and where that points into the plate the wall lies above it:
  // the start found none, its points were strays, and a bump up the wall beat the hole (half of
  // the generated holes through a plate 2 thick). Where the points off the plate above it are a
  // wall (its middle empty: four times as dense in the ring 0.4 < rho < 1.2 as inside rho < 0.4,
  // which a bore under a chamfer of half the minor radius still leaves empty; ten or more) and
  // twice as many as those below, the normal turns away from them;
  // a bump's points fill the middle and turn nothing (a hole under a bump, fitted upside down,
  // is no answer to ask for); with the file's normals it stays theirs.
  if (region.normals.empty()) {
    double ring[2] = {0, 0}, inner[2] = {0, 0}; // [0] above the plate, [1] below
    for (std::size_t i = 0; i < region.points.size(); ++i) {
      if (region.outlier[i] || std::abs(z[i]) <= plate_band) continue;
      const Vec3 l = p.pose.to_local(region.points[i]);
      const double rho2 = std::pow(l.x() / p.radius_u, 2) + std::pow(l.y() / p.radius_v, 2);
      const int side = z[i] > 0 ? 0 : 1;
      if (rho2 > kInnerRho2 && rho2 < kRingRho2) ring[side] += 1;
      if (rho2 <= kInnerRho2) inner[side] += 1;
    }
    const bool wall_above =
        ring[0] >= kMinWallPoints && ring[0] / (kRingRho2 - kInnerRho2) > kWallCrowding * inner[0] / kInnerRho2;
    if (wall_above && ring[0] > kWallSideRatio * ring[1]) {
      p.pose = Pose::from_axes(p.pose.center, -p.pose.normal(), p.pose.axis());
      for (double& x : z) x = -x;
    }
  }
  // A wall: points below the plate inside (or at) the footprint, crowded at the rim as a wall's
  // are (twice as dense per unit area in the ring 0.8 < rho < 1.2 as inside rho < 0.7). Points
  // spread over the inside are no wall: on a low bump (the plate's normal turned over) they
  // grew a "chimney" about its top, a surface beside the plate that noisy points snapped to.
  std::vector<double> below;
  double ring = 0, inside = 0;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i] || z[i] > -kPlateBandNoise * region.noise - region.spacing) continue;
    const Vec3 l = p.pose.to_local(region.points[i]);
    const double rho2 = std::pow(l.x() / p.radius_u, 2) + std::pow(l.y() / p.radius_v, 2);
    if (rho2 < kBelowRho2) below.push_back(-z[i]);
    if (rho2 > kRimRho2 && rho2 < kRingRho2) ring += 1;
    if (rho2 < kInsideRho2) inside += 1;
  }
  const bool wall = ring / (kRingRho2 - kRimRho2) > kRimCrowding * inside / kInsideRho2;
  p.depth = below.size() >= kMinWallPoints && wall
                ? std::min(quantile(below, kDepthQuantile), kMaxDepth * patch_size(region.patch) / 2)
                : 0.0;
  const double bound = patch_size(region.patch) / 2;
  p.radius_u = std::min(p.radius_u, starts::kMaxExtentShare * bound);
  p.radius_v = std::min(p.radius_v, starts::kMaxExtentShare * bound);
  return std::make_unique<HoleTemplate>(p, region.patch);
}

// Whether data surrounds a hole: just outside its rim, in at least 12 of 16 directions, there
// is a point of the region within a few spacings.
bool enclosed(const Region& region, const HoleParams& world, const Base& base) {
  int found = 0;
  for (int k = 0; k < 16; ++k) {
    const double a = 2 * M_PI * k / 16;
    const Vec3 rim = world.pose.to_world(
        lifted(base, Vec3(1.15 * world.radius_u * std::cos(a), 1.15 * world.radius_v * std::sin(a), 0)));
    const double d = region.inlier_tree->distance(region.to_local(rim));
    found += d <= std::max(3 * region.spacing, 0.1 * world.radius_v / region.scale);
  }
  return found >= 12;
}

// ---- deform: the rim moves, the plate follows ----------------------------------------------------

std::vector<Vec3> deform_hole(const std::vector<Vec3>& points, const HoleTemplate& hole,
                              const std::map<std::string, double>& f, double falloff) {
  const HoleParams& h = hole.params;
  const double ka = f.at("radius_u"), kb = f.at("radius_v"), kd = f.at("depth");
  if (f.at("chamfer") != 1)
    throw InvalidEdit(
        "a hole's chamfer is measured, not edited: it cannot be scaled (scale its radius or depth; the chamfer moves "
        "with the rim)");
  if (kd != 1 && !(h.depth > 0))
    throw InvalidEdit(
        "a hole in a sheet (depth 0) has no depth to scale: it cannot be deepened (its wall was not measured)");
  const PatchFrame frame = patch_frame(hole.patch, h.pose);
  // The plate follows the rim out to the elliptic radius rho_out, inside the patch: points with
  // elliptic radius under rho_out lie within rho_out a of the center.
  const Vec3 c = h.pose.center - frame.c;
  const double room = std::min(hole.patch.length_x / 2 - std::abs(c.dot(frame.e1)),
                               hole.patch.length_y / 2 - std::abs(c.dot(frame.e2)));
  const double a_max = std::max({h.radius_u, h.radius_v, ka * h.radius_u, kb * h.radius_v});
  const double rho_out = room * (1 - falloff) / a_max;
  // along a ray the plate's map rho -> rho (1 + (k - 1) sigma(rho)) must not fold: its slope
  // 1 + (k - 1) (sigma + rho sigma') stays positive
  if (!(rho_out > 1.05))
    throw InvalidEdit(
        "the hole's patch leaves no room around its rim to move the plate: it cannot be scaled; fit it with a larger "
        "region");
  for (double k : {ka, kb})
    for (int i = 0; i <= 200; ++i) {
      const double rho = 1 + (rho_out - 1) * i / 200.0, x = (rho_out - rho) / (rho_out - 1);
      const double slope = 1 + (k - 1) * (smoothstep(x) - rho * smoothstep_slope(x) / (rho_out - 1));
      if (!(slope > 0.1))
        throw InvalidEdit("the hole cannot change by a factor " + message_number(k) +
                          " within its patch (the plate around it would fold over); fit it with a larger region");
    }
  std::vector<Vec3> out(points);
  Eigen::VectorXd off; // (each point's distance from the hole's surface: its wall's points are on it)
  hole.surface_distances(points, off, nullptr);
  for (std::size_t k = 0; k < out.size(); ++k) {
    if ((k & 4095) == 0) throw_if_stop_requested();
    Vec3& p = out[k];
    const double w = patch_weight(frame, hole.patch, p, off[static_cast<Eigen::Index>(k)], falloff);
    if (w == 0) continue;
    const Vec3 l = h.pose.to_local(p);
    const double rho = std::hypot(l.x() / h.radius_u, l.y() / h.radius_v);
    Vec3 moved = l;
    if (rho <= 1) { // the hole and its wall scale with it
      moved.x() *= ka, moved.y() *= kb;
    } else if (rho < rho_out) {
      const double sigma = smoothstep((rho_out - rho) / (rho_out - 1));
      moved.x() *= 1 + (ka - 1) * sigma;
      moved.y() *= 1 + (kb - 1) * sigma;
    }
    // the depth: below the plate, at the rim and inside it, fading out over a quarter of the
    // radius beyond (the wall's points scatter to either side of the rim)
    if (l.z() < 0 && kd != 1) moved.z() *= 1 + (kd - 1) * smoothstep((1.25 - rho) / 0.25);
    p += w * (h.pose.to_world(moved) - h.pose.to_world(l));
  }
  return out;
}

class HoleKind final : public TemplateKind {
 public:
  TemplateType type() const override { return TemplateType::hole; }
  std::string name() const override { return "hole"; }
  double fit_cost() const override {
    return 2.5;
  } // (its void term and rim: 2 to 7 times a bump's in benchmarks/REPORT.md)
  const std::vector<ParameterSpec>& intrinsics() const override {
    static const std::vector<ParameterSpec> specs{{"radius_u", ParameterRole::extent},
                                                  {"radius_v", ParameterRole::extent},
                                                  {"depth", ParameterRole::depth},
                                                  {"chamfer", ParameterRole::depth, 0.0}};
    return specs;
  }
  std::vector<std::pair<std::string, std::vector<std::string>>> scale_aliases() const override {
    return {{"radius", {"radius_u", "radius_v"}}};
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<HoleTemplate>(HoleParams{pose, q[0], q[1], q[2], q[3]}, patch);
  }
  std::unique_ptr<FeatureTemplate> start(const Region& region) const override { return start_hole(region); }
  // a >= b, the axis's largest component positive (a hole has no up: its normal stays the base's)
  void canonicalize(FeatureTemplate& t, bool) const override {
    ffit::canonicalize(static_cast<HoleTemplate&>(t).params);
  }
  std::unique_ptr<ObjectiveTerm> objective_term(const StageContext& context,
                                                const FeatureTemplate& start) const override {
    return std::make_unique<VoidTerm>(context, static_cast<const HoleTemplate&>(start));
  }
  // The reverse direction fits the rim itself; without that (the forward direction, or a rim
  // that did not refine the fit), the sampled plate's nearest points lie beyond the true rim,
  // so the void the fit finds is larger than the hole by about the sampling gap: it comes off
  // both radii. Then the wall and its chamfer are measured about the rim (refine_wall).
  std::optional<Refinement> refine(const Region& region, FeatureTemplate& local, Direction direction) const override {
    HoleTemplate& hole = static_cast<HoleTemplate&>(local);
    std::optional<Refinement> rim = direction == Direction::reverse ? refine_rim(region, hole) : std::nullopt;
    if (!rim) {
      const double gap = hole_gap_spacings * region.spacing;
      HoleParams& p = hole.params;
      p.radius_u = std::max(p.radius_u - gap, 0.5 * p.radius_u),
      p.radius_v = std::max(p.radius_v - gap, 0.5 * p.radius_v);
    }
    refine_wall(region, hole);
    return rim;
  }
  // The data surrounds the hole (its void lies inside the region, where the base would hold
  // points), and the hole with its void explains the points better than the base alone (the
  // void's evidence is in its BIC: `void_evidence`).
  Verdict judge(const Region& region, const FeatureTemplate& world, const Evidence& e) const override {
    const HoleParams& h = static_cast<const HoleTemplate&>(world).params;
    Verdict v = TemplateKind::judge(region, world, e);
    if (!enclosed(region, h, world.base))
      v.found = false, v.failure = "its T^O does not lie in a void the data surrounds";
    return v;
  }

  // The disk inside the rim, its blur left out: the points near the plate in it, and the plate's
  // density in the ring 1 <= rho <= 1.6 around it (as the rim's refinement reads it).
  std::optional<VoidEvidence> void_evidence(const Region& region, const FeatureTemplate& local) const override {
    const HoleParams& h = static_cast<const HoleTemplate&>(local).params;
    const double band = 3 * region.noise + region.spacing;
    const double inner = std::max(0.5, 1 - band / h.radius_v);
    VoidEvidence out;
    std::size_t ring = 0;
    std::vector<Vec3> column; // off the plate over the void: in it unless the hole's surface (its wall) holds them
    for (std::size_t i = 0; i < region.points.size(); ++i) {
      if (region.outlier[i]) continue;
      const Vec3 l = h.pose.to_local(region.points[i]);
      const double rho = std::hypot(l.x() / h.radius_u, l.y() / h.radius_v);
      if (std::abs(above_base(local.base, l)) > band) {
        if (rho < inner) column.push_back(region.points[i]);
        continue;
      }
      if (rho < inner)
        ++out.inside;
      else if (rho >= 1 && rho <= 1.6)
        ++ring;
    }
    if (!column.empty()) {
      Eigen::VectorXd d;
      local.surface_distances(column, d, nullptr);
      for (Eigen::Index k = 0; k < d.size(); ++k) out.inside += std::abs(d[k]) > band;
    }
    if (h.depth > 0) out.wall = wall_depths(region, static_cast<const HoleTemplate&>(local), 0).size();
    out.area = M_PI * h.radius_u * h.radius_v * inner * inner;
    out.density = static_cast<double>(ring) / (M_PI * h.radius_u * h.radius_v * (1.6 * 1.6 - 1));
    return out;
  }

  // The rim is fitted to where the plate's points end (refine_rim), not to their distances.
  // The depth, to where the wall's points end (refine_wall).
  std::vector<int> boundary_parameters() const override { return {0, 1, 5, 6, 7, 8}; }
  // The largest empty ellipse of a uniform sample of density lambda overshoots the true rim by a
  // gap that is exponential: moving one parameter by x sweeps the area S x outside the rim on
  // one side, which holds no point with probability exp(-lambda S x), so its error's standard
  // deviation is 1 / (lambda S), with S per parameter: a center shift across a semi-axis 2 times
  // the other semi-axis, a radius (pi / 2) times the other, a turn |a^2 - b^2| (none for a circle,
  // whose turn is free); `rim_error_factor` makes it the root-mean-square error.
  void boundary_variances(const Region&, const FeatureTemplate& own, const VoidEvidence* evidence,
                          Eigen::VectorXd& variance) const override {
    const HoleParams& h = static_cast<const HoleTemplate&>(own).params;
    const double lambda = evidence ? evidence->density : 0.0;
    const double a = h.radius_u, b = h.radius_v;
    const auto var = [&](double swept) {
      const double se = rim_error_factor / (lambda * swept);
      return lambda > 0 && swept > 0 ? se * se : std::numeric_limits<double>::infinity();
    };
    variance[0] = var(2 * b), variance[1] = var(2 * a), variance[5] = var(std::abs(a * a - b * b));
    variance[6] = var(M_PI / 2 * b), variance[7] = var(M_PI / 2 * a);
    // the wall's end: n points over its depth d, the gap beyond the last one exponential with
    // mean d / n (the same argument along the wall's depth); a sheet's depth is held at 0
    if (h.depth > 0) {
      const std::size_t n = evidence ? evidence->wall : 0;
      const double se = rim_error_factor * h.depth / static_cast<double>(n);
      variance[8] = n > 0 ? se * se : std::numeric_limits<double>::infinity();
    } else {
      variance[8] = 0;
    }
  }

  // the ring just outside the rim, where `enclosed` looks for the plate
  std::vector<Vec3> footprint_border(const FeatureTemplate& t, int count) const override {
    const HoleParams& h = static_cast<const HoleTemplate&>(t).params;
    std::vector<Vec3> out;
    for (int k = 0; k < count; ++k) {
      const double a = 2 * M_PI * k / count;
      out.push_back(
          h.pose.to_world(lifted(t.base, Vec3(1.15 * h.radius_u * std::cos(a), 1.15 * h.radius_v * std::sin(a), 0))));
    }
    return out;
  }
  // the plate about the rim, and the wall
  bool supports(const FeatureTemplate& t, const Vec3& p) const override {
    const HoleParams& h = static_cast<const HoleTemplate&>(t).params;
    const Vec3 l = h.pose.to_local(p);
    const double rho = std::hypot(l.x() / h.radius_u, l.y() / h.radius_v);
    return (rho > 0.9 && rho < 1.5) || (rho < 1.1 && above_base(t.base, l) < 0);
  }
  std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                           const std::map<std::string, double>& factors, double falloff) const override {
    return deform_hole(points, static_cast<const HoleTemplate&>(fitted), factors, falloff);
  }
};

} // namespace

const TemplateKind& hole_kind() {
  static const HoleKind kind;
  return kind;
}

void canonicalize(HoleParams& params) { surface::canonicalize_axes(params); }

} // namespace ffit
