// The ridge of docs/templates.md: its surface, its kind. Domain coordinates: piece 0, (s, t) patch
// coordinates.
#include "ffit/templates/ridge.h"
#include "ffit/templates/kind.h"

#include <cmath>

#include "starts.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

template <class T, class Q>
V3<T> ridge_point(const Q& q, const FrameT<T>& fr, const Sample& smp, BaseType base) {
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> b = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  const T y = (b - p.o).dot(p.v) / q[7];
  return on_base<T>(base, q, 8, p, b) + (q[6] * profile_sq<T>(y * y)) * p.n;
}

// z = h phi(y / w) of the ridge and its slopes; false beyond the band, where they are 0.
template <class S>
bool ridge_field(const S& h, const S& w, const S& y, S& f, S& fx, S& fy) {
  const S v = y / w;
  fx = S(0);
  if (value_of(v * v) >= 1.0) {
    f = fy = S(0);
    return false;
  }
  const S g = S(1) - v * v;
  f = h * g * g * g;
  fy = S(-6) * h * g * g * v / w;
  return true;
}

// q: the intrinsics, then the base's entries
template <class T, class Q>
T ridge_distance(const V3<T>& l, const Q& q, BaseType base) {
  return height_field_distance<T>(l, plus_base<T>(base, q, 2, [&](const T&, const T& y, T& f, T& fx, T& fy) {
                                    ridge_field<T>(q[0], q[1], y, f, fx, fy);
                                  }));
}

} // namespace

std::vector<std::string> RidgeTemplate::parameter_names() const {
  return with_pose_names({"height", "half_width"}, base);
}
Eigen::VectorXd RidgeTemplate::parameters() const {
  return pack(params.pose, {params.height, params.half_width}, base);
}
void RidgeTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 8, "ridge", base);
  params.height = q[6], params.half_width = q[7];
}
namespace surface {

template <>
struct Shape<RidgeTemplate> {
  static constexpr int size = 8;
  template <class T, class Q>
  static V3<T> point(const Q& q, const FrameT<T>& frame, const Sample& s, BaseType base) {
    return ridge_point<T>(q, frame, s, base);
  }
  template <class T, class Q>
  static T distance(const V3<T>& l, const Q& q, BaseType base) {
    return ridge_distance<T>(l, q, base);
  }
  template <class Q, class G>
  static bool alone(BaseType type, const Vec3& l, const Q& q, double& value, Vec3& gl, G& gq) {
    // beyond the band at every step of the foot: the base alone
    if (type == BaseType::plane) {
      const double v = l.y() / q[1];
      if (!(v * v >= 1.0)) return false;
      value = flat_height_distance(l.z(), 0.0, gl.z());
      return true;
    }
    return base_alone<2>(
        type, q, l,
        [&](double, double y, double& f, double& fx, double& fy) {
          return ridge_field<double>(q[0], q[1], y, f, fx, fy) ? Flat::no : Flat::zero;
        },
        value, gl, gq);
  }
};

} // namespace surface

template class PatchTemplate<RidgeTemplate, RidgeParams>;

Layout RidgeTemplate::layout(int n) const { return band_layout(n, patch, params.pose, params.half_width); }

// ---- the kind ---------------------------------------------------------------------------------

namespace {

class RidgeKind final : public TemplateKind {
 public:
  TemplateType type() const override { return TemplateType::ridge; }
  std::string name() const override { return "ridge"; }
  const std::vector<ParameterSpec>& intrinsics() const override {
    static const std::vector<ParameterSpec> specs{{"height", ParameterRole::height},
                                                  {"half_width", ParameterRole::extent}};
    return specs;
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<RidgeTemplate>(RidgeParams{pose, q[0], q[1]}, patch);
  }

  // The band's moments of the points on the feature's side (trimmed across it only); the
  // least-squares height.
  std::unique_ptr<FeatureTemplate> start(const Region& region) const override {
    const std::vector<double> z = starts::heights(region);
    const starts::Smoothed smoothed = starts::smoothed_heights(region, z);
    const int sign = starts::feature_sign(region, smoothed);
    const starts::Moments m = starts::footprint(region, smoothed, sign, true);
    const double bound = patch_size(region.patch) / 2, floor = starts::kMinWidthSpacings * region.spacing;
    RidgeParams p;
    p.pose = Pose::from_axes(m.center, region.base.normal(), m.major);
    p.half_width = std::clamp(std::sqrt(starts::kBandMoment * m.var_minor), floor, starts::kMaxExtentShare * bound);
    const double w = p.half_width;
    p.height = starts::fit_height(p.pose, region, z, sign, [&](const Vec3& l) { return profile(l.y() / w); });
    return std::make_unique<RidgeTemplate>(p, region.patch);
  }

  // height >= 0 on bare point sets; the center over the patch's center, the axis's largest
  // component positive
  void canonicalize(FeatureTemplate& t, bool oriented) const override {
    RidgeTemplate& r = static_cast<RidgeTemplate&>(t);
    if (!oriented && r.params.height < 0) r.params.height = -r.params.height, flip_normal(r.params.pose);
    center_line_feature(r.params.pose, r.patch, base_keeps_slides(t));
  }

  std::vector<int> slides() const override { return {0}; }
  std::vector<Vec3> footprint_border(const FeatureTemplate& t, int count) const override {
    const RidgeParams& r = static_cast<const RidgeTemplate&>(t).params;
    return band_border(r.pose, t.base, r.half_width, 0.0, 0.0, count);
  }
  bool supports(const FeatureTemplate& t, const Vec3& p) const override {
    const RidgeParams& r = static_cast<const RidgeTemplate&>(t).params;
    return std::abs(r.pose.to_local(p).y()) < r.half_width;
  }
  // at the crest: z'' = -6 h / w^2
  double curvature_radius(const FeatureTemplate& t) const override {
    const RidgeParams& r = static_cast<const RidgeTemplate&>(t).params;
    return r.half_width * r.half_width / (6 * std::abs(r.height));
  }
  double bend_width(const FeatureTemplate& t) const override {
    return static_cast<const RidgeTemplate&>(t).params.half_width;
  }

  Section section(const FeatureTemplate& instance, int count, double extent) const override {
    return band_section(count, extent, static_cast<const RidgeTemplate&>(instance).params.half_width);
  }
  std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                           const std::map<std::string, double>& factors, double falloff) const override {
    const std::unique_ptr<FeatureTemplate> after = scaled(fitted, factors);
    const RidgeParams& b = static_cast<const RidgeTemplate&>(fitted).params;
    const RidgeParams& a = static_cast<const RidgeTemplate&>(*after).params;
    const auto z = [](const RidgeParams& p) {
      return [p](double, double y) { return p.height * profile(y / p.half_width); };
    };
    return deform_height_field(points, fitted, falloff, z(b), z(a));
  }
};

} // namespace

const TemplateKind& ridge_kind() {
  static const RidgeKind kind;
  return kind;
}

} // namespace ffit
