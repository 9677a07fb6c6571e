// The bump of docs/templates.md: its surface, its kind. Domain coordinates: piece 0, (s, t) patch
// coordinates.
#include "ffit/templates/bump.h"
#include "ffit/templates/kind.h"

#include <cmath>

#include "starts.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

// (on its base: the patch point lifted onto the base, the bump's height added along the normal)
template <class T, class Q>
V3<T> bump_point(const Q& q, const FrameT<T>& fr, const Sample& smp, BaseType base) {
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> b = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  const V3<T> d = b - p.o;
  const T x = d.dot(p.u) / q[7], y = d.dot(p.v) / q[8];
  return on_base<T>(base, q, 9, p, b) + (q[6] * profile_sq<T>(x * x + y * y)) * p.n;
}

// z = h phi(rho) of the bump and its slopes, in any scalar type S; false beyond the ellipse,
// where they are 0.
template <class S>
bool bump_field(const S& h, const S& a, const S& b, const S& x, const S& y, S& f, S& fx, S& fy) {
  const S u = x / a, v = y / b;
  const S r2 = u * u + v * v;
  if (value_of(r2) >= 1.0) {
    f = fx = fy = S(0);
    return false;
  }
  const S g = S(1) - r2;
  f = h * g * g * g;
  const S k = S(-6) * h * g * g; // d f / d(r2); d(r2)/dx = 2 u / a
  fx = k * u / a, fy = k * v / b;
  return true;
}

// q: the intrinsics, then the base's entries
template <class T, class Q>
T bump_distance(const V3<T>& l, const Q& q, BaseType base) {
  return height_field_distance<T>(l, plus_base<T>(base, q, 3, [&](const T& x, const T& y, T& f, T& fx, T& fy) {
                                    bump_field<T>(q[0], q[1], q[2], x, y, f, fx, fy);
                                  }));
}

} // namespace

std::vector<std::string> BumpTemplate::parameter_names() const {
  return with_pose_names({"height", "radius_u", "radius_v"}, base);
}
Eigen::VectorXd BumpTemplate::parameters() const {
  return pack(params.pose, {params.height, params.radius_u, params.radius_v}, base);
}
void BumpTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 9, "bump", base);
  params.height = q[6], params.radius_u = q[7], params.radius_v = q[8];
}
namespace surface {

template <>
struct Shape<BumpTemplate> {
  static constexpr int size = 9;
  template <class T, class Q>
  static V3<T> point(const Q& q, const FrameT<T>& frame, const Sample& s, BaseType base) {
    return bump_point<T>(q, frame, s, base);
  }
  template <class T, class Q>
  static T distance(const V3<T>& l, const Q& q, BaseType base) {
    return bump_distance<T>(l, q, base);
  }
  template <class Q, class G>
  static bool alone(BaseType type, const Vec3& l, const Q& q, double& value, Vec3& gl, G& gq) {
    // beyond the ellipse at every step of the foot: the base alone (on a plane, the foot stays
    // at the point's projection)
    if (type == BaseType::plane) {
      const double u = l.x() / q[1], v = l.y() / q[2];
      if (!(u * u + v * v >= 1.0)) return false;
      value = flat_height_distance(l.z(), 0.0, gl.z());
      return true;
    }
    return base_alone<3>(
        type, q, l,
        [&](double x, double y, double& f, double& fx, double& fy) {
          return bump_field<double>(q[0], q[1], q[2], x, y, f, fx, fy) ? Flat::no : Flat::zero;
        },
        value, gl, gq);
  }
};

} // namespace surface

template class PatchTemplate<BumpTemplate, BumpParams>;

Layout BumpTemplate::layout(int n) const {
  check_density(n);
  const InPatch at = in_patch(patch, params.pose);
  const double a = params.radius_u, b = params.radius_v;
  const double ex = std::sqrt(a * a * at.cos_a * at.cos_a + b * b * at.sin_a * at.sin_a);
  const double ey = std::sqrt(a * a * at.sin_a * at.sin_a + b * b * at.cos_a * at.cos_a);
  const double X = patch.length_x / 2, Y = patch.length_y / 2;
  return {grid_layout(graded_positions(n, -X, X, at.s, ex), graded_positions(n, -Y, Y, at.t, ey)), {}};
}

// ---- the kind ---------------------------------------------------------------------------------

namespace {

class BumpKind final : public TemplateKind {
 public:
  TemplateType type() const override { return TemplateType::bump; }
  std::string name() const override { return "bump"; }
  const std::vector<ParameterSpec>& intrinsics() const override {
    static const std::vector<ParameterSpec> specs{
        {"height", ParameterRole::height}, {"radius_u", ParameterRole::extent}, {"radius_v", ParameterRole::extent}};
    return specs;
  }
  std::vector<std::pair<std::string, std::vector<std::string>>> scale_aliases() const override {
    return {{"radius", {"radius_u", "radius_v"}}};
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<BumpTemplate>(BumpParams{pose, q[0], q[1], q[2]}, patch);
  }

  // The footprint's moments of the points on the feature's side; the least-squares height.
  std::unique_ptr<FeatureTemplate> start(const Region& region) const override {
    const std::vector<double> z = starts::heights(region);
    const starts::Smoothed smoothed = starts::smoothed_heights(region, z);
    const int sign = starts::feature_sign(region, smoothed);
    const starts::Moments m = starts::footprint(region, smoothed, sign, false);
    const double bound = patch_size(region.patch) / 2, floor = starts::kMinWidthSpacings * region.spacing;
    BumpParams p;
    p.pose = Pose::from_axes(m.center, region.base.normal(), m.major);
    p.radius_u = std::clamp(std::sqrt(starts::kEllipseMoment * m.var_major), floor, starts::kMaxExtentShare * bound);
    p.radius_v = std::clamp(std::sqrt(starts::kEllipseMoment * m.var_minor), floor, starts::kMaxExtentShare * bound);
    const double a = p.radius_u, b = p.radius_v;
    p.height = starts::fit_height(p.pose, region, z, sign,
                                  [&](const Vec3& l) { return profile(std::hypot(l.x() / a, l.y() / b)); });
    return std::make_unique<BumpTemplate>(p, region.patch);
  }

  // height >= 0 on bare point sets; a >= b, the axis's largest component positive
  void canonicalize(FeatureTemplate& t, bool oriented) const override {
    BumpParams& b = static_cast<BumpTemplate&>(t).params;
    if (!oriented && b.height < 0) b.height = -b.height, flip_normal(b.pose);
    ffit::canonicalize(b);
  }

  // the ellipse where the bump meets its base
  std::vector<Vec3> footprint_border(const FeatureTemplate& t, int count) const override {
    const BumpParams& b = static_cast<const BumpTemplate&>(t).params;
    std::vector<Vec3> out;
    for (int k = 0; k < count; ++k) {
      const double a = 2 * M_PI * k / count;
      out.push_back(b.pose.to_world(lifted(t.base, Vec3(b.radius_u * std::cos(a), b.radius_v * std::sin(a), 0))));
    }
    return out;
  }
  bool supports(const FeatureTemplate& t, const Vec3& p) const override {
    const BumpParams& b = static_cast<const BumpTemplate&>(t).params;
    const Vec3 l = b.pose.to_local(p);
    return std::pow(l.x() / b.radius_u, 2) + std::pow(l.y() / b.radius_v, 2) < 1;
  }

  // at the apex, across the smaller radius: z'' = -6 h / b^2
  double curvature_radius(const FeatureTemplate& t) const override {
    const BumpParams& b = static_cast<const BumpTemplate&>(t).params;
    return std::pow(std::min(b.radius_u, b.radius_v), 2) / (6 * std::abs(b.height));
  }
  double bend_width(const FeatureTemplate& t) const override {
    const BumpParams& b = static_cast<const BumpTemplate&>(t).params;
    return std::min(b.radius_u, b.radius_v);
  }

  // z_T changes; the points move along the normal
  std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                           const std::map<std::string, double>& factors, double falloff) const override {
    const std::unique_ptr<FeatureTemplate> after = scaled(fitted, factors);
    const BumpParams& b = static_cast<const BumpTemplate&>(fitted).params;
    const BumpParams& a = static_cast<const BumpTemplate&>(*after).params;
    const auto z = [](const BumpParams& p) {
      return [p](double x, double y) { return p.height * profile(std::hypot(x / p.radius_u, y / p.radius_v)); };
    };
    return deform_height_field(points, fitted, falloff, z(b), z(a));
  }
};

} // namespace

const TemplateKind& bump_kind() {
  static const BumpKind kind;
  return kind;
}

void canonicalize(BumpParams& params) { surface::canonicalize_axes(params); }

} // namespace ffit
