// The step of docs/templates.md: its surface, its kind. Domain coordinates: piece 0, (s, t) patch
// coordinates.
#include "ffit/templates/step.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Cholesky>

#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"
#include "starts.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

// The thresholds of the step's automatic start (docs/how-it-works.md, "Starts' thresholds"; its
// narrowest and widest start and its lowest height are starts.h's). Each is a property of the
// step's profile or of the search, not of a scan, so none is an option.

// The most inliers the plane plus step is fitted on (every k-th beyond): its sort and sums cost
// the same on any larger region, and the finest split still has 100 points a step.
constexpr std::size_t kSplitPoints = 20000;
// Fewer inliers than this give no split (the plane plus step has four unknowns at each): the
// start is the default one.
constexpr std::size_t kMinSplitPoints = 10;
// The default start's half-width, as a share of the patch's smaller side (where the points give
// no split).
constexpr double kDefaultHalfWidth = 0.1;
// The directions across the step first tried, over a half turn: every 10 degrees, as far apart as
// the finer search below reaches either side of the best.
constexpr int kDirections = 18;
// The points those directions are tried on (every k-th of the inliers beyond): the 18 of them
// cost under twice one direction on all the points.
constexpr std::size_t kCoarsePoints = 2000;
// The finer directions: kFineTurns either side of the best, each a kFineDivisions-th of a half
// turn (every 2 degrees out to 10, the coarse directions' spacing).
constexpr int kFineTurns = 5;
constexpr int kFineDivisions = 90;
// The splits tried along a direction: the quantiles of the points across it from kSplitLow to
// kSplitHigh (a step whose one level holds under a twentieth of the points lies at the patch's
// border), every kSplitStep, then every kFineSplitStep along the best direction on all the points.
constexpr double kSplitLow = 0.05;
constexpr double kSplitHigh = 0.95;
constexpr double kSplitStep = 0.025;
constexpr double kFineSplitStep = 0.005;
// The plane plus step is fitted again about its own normal where that turns more than this from
// the frame's (a degree: heights along the frame's normal then differ from those along the
// fitted one by under 1.5e-4, a factor cos 1), at most kRefitRounds times more (a bound on the
// start's cost).
constexpr double kRefitTurn = M_PI / 180;
constexpr int kRefitRounds = 3;
// The points on the riser: between kRiserLow and kRiserHigh of the way from the lower level to the
// upper, where S(t) is 0.2 to 0.8 (|t| < 0.30: their median |t| is kRiserMedian of the half-width).
constexpr double kRiserLow = 0.2;
constexpr double kRiserHigh = 0.8;
constexpr double kRiserMedian = 0.15;
// The fewest riser points a half-width is taken from their spread.
constexpr std::size_t kMinRiserPoints = 5;
// A step lower than this many noise levels has its width chosen by least squares among
// kLowStepWidths widths from the narrowest start to the widest, evenly in log (below, the points
// between the levels are mostly noise from both).
constexpr double kLowStepNoise = 10;
constexpr int kLowStepWidths = 12;

// S(t) of the step and its slope, in any scalar type: 1/2 + 35/32 (t - t^3 + 3/5 t^5 - 1/7 t^7)
// inside the band, 0 and 1 beyond it.
template <class S>
void step_shape(const S& t, S& value, S& slope) {
  if (value_of(t) <= -1.0) {
    value = S(0), slope = S(0);
    return;
  }
  if (value_of(t) >= 1.0) {
    value = S(1), slope = S(0);
    return;
  }
  const S t2 = t * t;
  value = S(0.5) + S(35.0 / 32.0) * t * (S(1) + t2 * (S(-1) + t2 * (S(0.6) + t2 * S(-1.0 / 7.0))));
  const S g = S(1) - t2;
  slope = S(35.0 / 32.0) * g * g * g;
}

template <class T, class Q>
V3<T> step_point(const Q& q, const FrameT<T>& fr, const Sample& smp, BaseType base) {
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> b = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  T value, slope;
  step_shape<T>((b - p.o).dot(p.v) / q[7], value, slope);
  return on_base<T>(base, q, 8, p, b) + (q[6] * value) * p.n;
}

// z = h S(y / w) and its slopes.
template <class S>
void step_field(const S& h, const S& w, const S& y, S& f, S& fx, S& fy) {
  S value, slope;
  step_shape<S>(y / w, value, slope);
  f = h * value;
  fx = S(0);
  fy = h * slope / w;
}

// q: the intrinsics, then the base's entries
template <class T, class Q>
T step_distance(const V3<T>& l, const Q& q, BaseType base) {
  return height_field_distance<T>(l, plus_base<T>(base, q, 2, [&](const T&, const T& y, T& f, T& fx, T& fy) {
                                    step_field<T>(q[0], q[1], y, f, fx, fy);
                                  }));
}

} // namespace

double step_profile(double t) {
  double value, slope;
  step_shape<double>(t, value, slope);
  return value;
}

std::vector<std::string> StepTemplate::parameter_names() const {
  return with_pose_names({"height", "half_width"}, base);
}
Eigen::VectorXd StepTemplate::parameters() const { return pack(params.pose, {params.height, params.half_width}, base); }
void StepTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 8, "step", base);
  params.height = q[6], params.half_width = q[7];
}
namespace surface {

template <>
struct Shape<StepTemplate> {
  static constexpr int size = 8;
  template <class T, class Q>
  static V3<T> point(const Q& q, const FrameT<T>& frame, const Sample& s, BaseType base) {
    return step_point<T>(q, frame, s, base);
  }
  template <class T, class Q>
  static T distance(const V3<T>& l, const Q& q, BaseType base) {
    return step_distance<T>(l, q, base);
  }
  template <class Q, class G>
  static bool alone(BaseType type, const Vec3& l, const Q& q, double& value, Vec3& gl, G& gq) {
    // on a plane, beyond the band: the lower level z = 0 or the upper one z = height (step_shape's
    // first two branches); on a curved base, on one level at every step of the foot (the field's
    // three evaluations): the base alone, raised by the height on the upper level
    if (type == BaseType::plane) {
      // (step_field's slope h 0 / w is NaN for a zero width or a height not finite: the dual
      // numbers' answer then, not this one)
      if (!(std::isfinite(q[0]) && q[1] != 0)) return false;
      const double t = l.y() / q[1];
      if (t <= -1.0) {
        value = flat_height_distance(l.z(), 0.0, gl.z());
        return true;
      }
      if (!(t >= 1.0)) return false;
      value = flat_height_distance(l.z(), q[0], gl.z());
      gq[0] = -gl.z();
      return true;
    }
    return base_alone<2>(
        type, q, l,
        [&](double, double y, double& f, double& fx, double& fy) {
          step_field<double>(q[0], q[1], y, f, fx, fy);
          const double t = y / q[1];
          return t <= -1.0 ? Flat::zero : t >= 1.0 ? Flat::height : Flat::no;
        },
        value, gl, gq);
  }
};

} // namespace surface

template class PatchTemplate<StepTemplate, StepParams>;

Layout StepTemplate::layout(int n) const { return band_layout(n, patch, params.pose, params.half_width); }

// ---- the kind ---------------------------------------------------------------------------------

namespace {

// The representation moved to the other side of the step: origin on the upper base, axis and
// v reversed, height negated (the same surface, docs/templates.md).
void reverse_axis(StepParams& p) {
  const Mat3 R = p.pose.matrix();
  p.pose = Pose::from_axes(p.pose.center + p.height * R.col(2), R.col(2), -R.col(0));
  p.height = -p.height;
}

// The normal turned to the other side, the axis kept: origin on the other base, v reversed,
// the height's sign kept (the surface rises along n x u either way).
void reverse_normal(StepParams& p) {
  const Mat3 R = p.pose.matrix();
  p.pose = Pose::from_axes(p.pose.center + p.height * R.col(2), -R.col(2), R.col(0));
}

// The automatic start: the direction across the step and the split into two levels that a plane
// plus a sharp step `z = c0 + c1 s + c2 t + H [t > t0]` (t across, s along) fits best, by least
// squares at each split (every 10 degrees, then finer near the best), give the lower base's
// plane, the middle line t0 and the height H; the half-width comes from how far the points
// between the levels (20% to 80% of the way) spread about t0. (The slope of the points'
// least-squares plane is no guide to the direction: the robust base plane may lie on either
// level, or across both at a tilt of its own; a step 1.5 high on a 14-wide patch started along
// its own axis that way.)
std::unique_ptr<FeatureTemplate> start_step(const Region& region) {
  // The plane plus step is fitted in a frame and gives a normal of its own; where that turns more
  // than a degree from the frame's, it is fitted again in a frame about it (at most three times
  // more). The region's base plane lies across both levels where the region is narrow across the
  // step: on CGAL's cube.pwn a box 0.07 across an edge 0.05 high has it 57 degrees off, and one
  // fit turned that to 34.
  Pose base = region.base;
  for (int round = 0;; ++round) {
    const Vec3 n0 = base.normal(), e1 = base.axis(), e2 = base.v();
    std::vector<Eigen::Vector3d> xyz; // in-plane x, y and height, of at most 20,000 inliers
    const std::size_t stride = std::max<std::size_t>(1, region.points.size() / kSplitPoints);
    for (std::size_t i = 0; i < region.points.size(); i += stride) {
      if (region.outlier[i]) continue;
      const Vec3 d = region.points[i] - base.center;
      xyz.emplace_back(d.dot(e1), d.dot(e2), d.dot(n0));
    }
    const double bound = patch_size(region.patch) / 2, floor = starts::kMinWidthSpacings * region.spacing,
                 widest = starts::kMaxExtentShare * bound;
    StepParams p;
    p.pose = Pose::from_axes(region.patch.center, n0, e1);
    p.height = starts::kMinHeightNoise * region.noise;
    p.half_width = std::clamp(kDefaultHalfWidth * patch_size(region.patch), floor, widest);
    if (xyz.size() < kMinSplitPoints) return std::make_unique<StepTemplate>(p, region.patch);
    // The best split of the points along a direction `across` (in-plane unit vector): the plane
    // plus sharp step fitted at each split between quantiles lo and hi, every dq, of every k-th
    // point.
    struct Split {
      Eigen::Vector2d across = Eigen::Vector2d(0, 1);
      double t0 = 0, sse = std::numeric_limits<double>::infinity();
      Eigen::Vector4d beta = Eigen::Vector4d::Zero();
    };
    // (sorted along `across`, the split's sums are the totals' and the suffix sums' beyond it:
    // each split costs a 4 x 4 solve, not a pass over the points)
    auto best_split = [&](const Eigen::Vector2d& across, double lo, double hi, double dq, std::size_t k) {
      struct Pt {
        double t, s, z;
      };
      std::vector<Pt> pts;
      for (std::size_t i = 0; i < xyz.size(); i += k)
        pts.push_back({across.x() * xyz[i].x() + across.y() * xyz[i].y(),
                       -across.y() * xyz[i].x() + across.x() * xyz[i].y(), xyz[i].z()});
      std::sort(pts.begin(), pts.end(), [](const Pt& a, const Pt& b) { return a.t < b.t; });
      // all points: sums of x x^T over (1, s, t) and of x z; beyond each index (suffix): of 1, s, t, z
      Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
      Eigen::Vector3d b = Eigen::Vector3d::Zero();
      double zz = 0;
      for (const Pt& q : pts) {
        const Eigen::Vector3d x(1, q.s, q.t);
        A += x * x.transpose(), b += x * q.z, zz += q.z * q.z;
      }
      std::vector<Eigen::Vector4d> suffix(pts.size() + 1, Eigen::Vector4d::Zero());
      for (std::size_t i = pts.size(); i-- > 0;)
        suffix[i] = suffix[i + 1] + Eigen::Vector4d(1, pts[i].s, pts[i].t, pts[i].z);
      Split best;
      best.across = across;
      for (double q = lo; q <= hi + 1e-9; q += dq) {
        const double t0 =
            pts[static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(pts.size() - 1))].t;
        // the points beyond the split: t > t0
        const std::size_t first = static_cast<std::size_t>(
            std::upper_bound(pts.begin(), pts.end(), t0, [](double v, const Pt& p) { return v < p.t; }) - pts.begin());
        const Eigen::Vector4d& u = suffix[first];
        Eigen::Matrix4d M;
        M.topLeftCorner<3, 3>() = A;
        M.block<3, 1>(0, 3) = u.head<3>();
        M.block<1, 3>(3, 0) = u.head<3>().transpose();
        M(3, 3) = u[0];
        const Eigen::Vector4d r(b[0], b[1], b[2], u[3]);
        const Eigen::LDLT<Eigen::Matrix4d> ldlt(M);
        if (ldlt.info() != Eigen::Success) continue;
        const Eigen::Vector4d beta = ldlt.solve(r);
        const double sse = zz - beta.dot(r);
        if (beta.allFinite() && std::isfinite(sse) && sse < best.sse) best.t0 = t0, best.sse = sse, best.beta = beta;
      }
      return best;
    };
    const auto direction = [](double angle) { return Eigen::Vector2d(std::cos(angle), std::sin(angle)); };
    // every 10 degrees on at most 2,000 points; then within 10 degrees of the best, every 2; then
    // the split to a quarter of a percent on all of them
    // (the first 18 directions side by side, each in its slot, then taken in order: the same
    // choice on any number of threads; the finer ones in turn, each about the best so far)
    const std::size_t coarse = std::max<std::size_t>(1, xyz.size() / kCoarsePoints);
    Split best;
    double best_angle = 0;
    {
      std::vector<Split> splits(kDirections);
      parallel_for(
          splits.size(),
          [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k)
              splits[k] = best_split(direction(static_cast<double>(k) * M_PI / kDirections), kSplitLow, kSplitHigh,
                                     kSplitStep, coarse);
          },
          1);
      for (int k = 0; k < kDirections; ++k)
        if (splits[static_cast<std::size_t>(k)].sse < best.sse)
          best = splits[static_cast<std::size_t>(k)], best_angle = k * M_PI / kDirections;
    }
    for (int k = -kFineTurns; k <= kFineTurns; ++k) {
      const double angle = best_angle + k * M_PI / kFineDivisions;
      const Split c = best_split(direction(angle), kSplitLow, kSplitHigh, kSplitStep, coarse);
      if (c.sse < best.sse) best = c, best_angle = angle;
    }
    {
      const Split c = best_split(direction(best_angle), kSplitLow, kSplitHigh, kFineSplitStep, 1);
      if (std::isfinite(c.sse)) best = c;
    }
    if (!std::isfinite(best.sse)) return std::make_unique<StepTemplate>(p, region.patch);
    const double c0 = best.beta[0], cs = best.beta[1], ct = best.beta[2], H = best.beta[3];
    // (s, t) are coordinates along `along` and `et`; the plane's tilt along them turns the normal
    const Eigen::Vector2d& across = best.across;
    const Vec3 et = across.x() * e1 + across.y() * e2, along = -across.y() * e1 + across.x() * e2;
    const Vec3 normal = (n0 - cs * along - ct * et).normalized();
    if (round < kRefitRounds && normal.dot(n0) < std::cos(kRefitTurn)) {
      base = Pose::from_axes(base.center, normal, (along - along.dot(normal) * normal).normalized());
      continue;
    }
    // the middle line's point nearest the patch's center; the axis along it, so that v = n x u
    // points up the split (H > 0 on its far side)
    const double s_mid = (region.patch.center - base.center).dot(along);
    const Vec3 origin = base.center + s_mid * along + best.t0 * et + (c0 + cs * s_mid + ct * best.t0) * n0;
    p.pose = Pose::from_axes(origin, normal, et.cross(normal));
    p.height = H * normal.dot(n0);
    if (std::abs(p.height) < starts::kMinHeightNoise * region.noise)
      p.height = (p.height < 0 ? -starts::kMinHeightNoise : starts::kMinHeightNoise) * region.noise;
    // the points between the levels, near the middle line
    std::vector<double> spread;
    for (const Eigen::Vector3d& q : xyz) {
      const double t = across.x() * q.x() + across.y() * q.y(), s = -across.y() * q.x() + across.x() * q.y();
      const double f = (q.z() - (c0 + cs * s + ct * t)) / H;
      if (f > kRiserLow && f < kRiserHigh && std::abs(t - best.t0) < bound) spread.push_back(std::abs(t - best.t0));
    }
    // between 20% and 80% of the way, |t| < 0.30 w (S(0.3) = 0.80): the median is 0.15 w
    if (spread.size() >= kMinRiserPoints) p.half_width = std::clamp(median(spread) / kRiserMedian, floor, widest);
    // where the step is low against the noise, the points between the levels are mostly noise
    // from both and spread over the patch (a step 3 noise levels high on a patch of 4.8 started
    // at 4.4 times its width, and its fit stayed there, twice too high): the width is the one of
    // that spread and of widths from the floor to the bound (twelve, evenly in log) whose smooth
    // step, its plane and height fitted by least squares, leaves the least squared residual. (Not
    // where the step stands well above the noise, when the spread is the rise's own: on CGAL's
    // cube, a quarter of a narrow box's points on the vertical riser, the least squares took a
    // width from which the fit ran to the end of its height's map.)
    if (std::abs(H) < kLowStepNoise * region.noise) {
      std::vector<double> widths{p.half_width};
      for (int k = 0; k < kLowStepWidths; ++k)
        widths.push_back(floor * std::pow(widest / floor, k / (kLowStepWidths - 1.0)));
      double best_sse = std::numeric_limits<double>::infinity();
      for (double w : widths) {
        if (!(w >= floor && w <= widest)) continue;
        Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
        Eigen::Vector4d r = Eigen::Vector4d::Zero();
        double zz = 0;
        for (std::size_t i = 0; i < xyz.size(); i += coarse) {
          const Eigen::Vector3d& q = xyz[i];
          const double t = across.x() * q.x() + across.y() * q.y(), s = -across.y() * q.x() + across.x() * q.y();
          const Eigen::Vector4d x(1, s, t, step_profile((t - best.t0) / w));
          M += x * x.transpose(), r += x * q.z(), zz += q.z() * q.z();
        }
        const Eigen::LDLT<Eigen::Matrix4d> ldlt(M);
        if (ldlt.info() != Eigen::Success) continue;
        const Eigen::Vector4d beta = ldlt.solve(r);
        const double sse = zz - beta.dot(r);
        if (beta.allFinite() && sse < best_sse) best_sse = sse, p.half_width = w;
      }
    }
    return std::make_unique<StepTemplate>(p, region.patch);
  }
}

class StepKind final : public TemplateKind {
 public:
  TemplateType type() const override { return TemplateType::step; }
  std::string name() const override { return "step"; }
  double fit_cost() const override { return 1.3; } // (its start, on one thread, is a third of it)
  const std::vector<ParameterSpec>& intrinsics() const override {
    static const std::vector<ParameterSpec> specs{{"height", ParameterRole::height},
                                                  {"half_width", ParameterRole::extent}};
    return specs;
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<StepTemplate>(StepParams{pose, q[0], q[1]}, patch);
  }
  std::unique_ptr<FeatureTemplate> start(const Region& region) const override { return start_step(region); }

  // On bare point sets the normal's largest component positive; the axis's largest component
  // positive (the height's sign then says up or down along normal x axis); the center on the
  // middle line nearest the patch's center.
  void canonicalize(FeatureTemplate& t, bool oriented) const override {
    StepTemplate& st = static_cast<StepTemplate&>(t);
    StepParams& p = st.params;
    Eigen::Index k = 0;
    if (!oriented) {
      const Vec3 n = p.pose.normal();
      n.cwiseAbs().maxCoeff(&k);
      if (n[k] < 0) reverse_normal(p);
    }
    const Vec3 u = p.pose.axis();
    u.cwiseAbs().maxCoeff(&k);
    if (u[k] < 0) reverse_axis(p);
    const PatchFrame f = patch_frame(st.patch, p.pose);
    if (base_keeps_slides(t)) p.pose.center += (f.c - p.pose.center).dot(p.pose.axis()) * p.pose.axis();
  }

  std::vector<int> slides() const override { return {0}; }
  // the band's edges: the lower base at y = -w, the upper at y = w
  std::vector<Vec3> footprint_border(const FeatureTemplate& t, int count) const override {
    const StepParams& p = static_cast<const StepTemplate&>(t).params;
    return band_border(p.pose, t.base, p.half_width, 0.0, p.height, count);
  }
  bool supports(const FeatureTemplate& t, const Vec3& x) const override {
    const StepParams& p = static_cast<const StepTemplate&>(t).params;
    return std::abs(p.pose.to_local(x).y()) < p.half_width;
  }
  // the upper level (beyond the band on the side it rises to) lowered by h
  Vec3 onto_base(const FeatureTemplate& t, const Vec3& x) const override {
    const StepParams& p = static_cast<const StepTemplate&>(t).params;
    return p.pose.to_local(x).y() > 0 ? Vec3(x - p.height * p.pose.normal()) : x;
  }
  // |z''| = h 35/32 |phi'(t)| / w^2, largest at t = 1 / sqrt(5) where |phi'| = 1.717
  double curvature_radius(const FeatureTemplate& t) const override {
    const StepParams& p = static_cast<const StepTemplate&>(t).params;
    return p.half_width * p.half_width / (35.0 / 32.0 * 1.717 * std::abs(p.height));
  }
  double bend_width(const FeatureTemplate& t) const override {
    return static_cast<const StepTemplate&>(t).params.half_width;
  }

  Section section(const FeatureTemplate& instance, int count, double extent) const override {
    return band_section(count, extent, static_cast<const StepTemplate&>(instance).params.half_width);
  }
  // The height: each point moves along the normal by the change of height times the level share
  // S at its foot on the fitted profile (its nearest point there): the far level by all of it, the
  // riser's points by the share of the height they stand at (on a sharp step, whose band is
  // narrower than the noise, their y says nothing of where on the riser they are: at their y they
  // would jump to one level or the other, and the riser would open a gap). The half-width: at the
  // point's y, the profile's change, as for a bump's or ridge's edit.
  std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                           const std::map<std::string, double>& factors, double falloff) const override {
    const std::unique_ptr<FeatureTemplate> after = scaled(fitted, factors);
    const StepParams& b = static_cast<const StepTemplate&>(fitted).params;
    const StepParams& a = static_cast<const StepTemplate&>(*after).params;
    const auto z = [](const StepParams& p) {
      return [p](double, double y) { return p.height * step_profile(y / p.half_width); };
    };
    StepParams wide = b; // (the width first: the height then on the new width's profile)
    wide.half_width = a.half_width;
    std::vector<Vec3> out =
        a.half_width == b.half_width ? points : deform_height_field(points, fitted, falloff, z(b), z(wide));
    if (a.height == b.height) return out;
    const Patch& patch = static_cast<const StepTemplate&>(fitted).patch;
    const PatchFrame frame = patch_frame(patch, b.pose);
    const Vec3 n = b.pose.normal();
    const double h = b.height, w = wide.half_width;
    for (std::size_t k = 0; k < out.size(); ++k) {
      if ((k & 4095) == 0) throw_if_stop_requested();
      const Vec3 l = b.pose.to_local(out[k]);
      const double y = l.y(), zl = above_base(fitted.base, l);
      // the foot: the y_f nearest the point on the curve (y_f, h S(y_f / w)), within the point's
      // distance to the curve at its own y
      const double reach = std::abs(zl - h * step_profile(y / w));
      const auto squared = [&](double yf) { return (y - yf) * (y - yf) + std::pow(zl - h * step_profile(yf / w), 2); };
      double lo = y - reach, hi = y + reach;
      for (int i = 0; i < 60 && hi - lo > 1e-12 * (std::abs(y) + w); ++i) {
        const double m1 = lo + (hi - lo) / 3, m2 = hi - (hi - lo) / 3;
        if (squared(m1) < squared(m2))
          hi = m2;
        else
          lo = m1;
      }
      const double yf = 0.5 * (lo + hi);
      const double weight = patch_weight(frame, patch, out[k], zl - h * step_profile(yf / w), falloff);
      if (weight == 0) continue;
      out[k] += weight * (a.height - h) * step_profile(yf / w) * n;
    }
    return out;
  }
};

} // namespace

const TemplateKind& step_kind() {
  static const StepKind kind;
  return kind;
}

} // namespace ffit
