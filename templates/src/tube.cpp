// The tube instance of docs/templates.md: its surface, its kind.
//
// Domain coordinates: piece 0 (T^I wall): s axial in [-l/2, l/2], t angle (radians); piece 1
// (T^O disk): t angle, w in [0, 1] from the axis to the section scaled by 0.8.
#include "ffit/templates/tube.h"
#include "ffit/templates/kind.h"

#include <type_traits>

#include "ffit/kernel/error.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

template <class T, class Q>
V3<T> tube_point(const Q& q, const Sample& smp) {
  using std::cos;
  using std::sin;
  const PoseT<T> p = pose_t<T>(q);
  const T a = q[6], b = q[7];
  if (smp.piece == 0) return p.o + T(smp.s) * p.u + (b * cos(smp.t)) * p.v + (a * sin(smp.t)) * p.n;
  return p.o + (T(0.8) * T(smp.w)) * ((b * cos(smp.t)) * p.v + (a * sin(smp.t)) * p.n);
}

// The signed distance of a point (local coordinates: y along v, z along n) to the ellipse
// (y / b)^2 + (z / a)^2 = 1 across the axis: Sampson's first-order distance g (g - 1) / |grad g|
// of g = sqrt((y / b)^2 + (z / a)^2), exact for a circle and along either semi-axis, corrected
// once from the foot it gives (the error left is third order in the distance over the smallest
// radius of curvature b^2 / a). Inside negative.
template <class T>
T sampson(const T& y, const T& z, const T& a, const T& b) {
  using std::sqrt;
  const T g = sqrt(y * y / (b * b) + z * z / (a * a));
  const T h = sqrt(y * y / (b * b * b * b) + z * z / (a * a * a * a)); // g |grad g|
  return g * (g - T(1)) / h;
}
template <class T>
T tube_distance(const V3<T>& l, const T& a, const T& b) {
  using std::sqrt;
  const T y = l.y(), z = l.z();
  if constexpr (std::is_same_v<T, double>)
    if (a == b) return sqrt(y * y + z * z) - a; // a circle, exactly (its derivatives need the ellipse's form below)
  // on the axis the direction is undefined: the nearest wall is the minor semi-axis away
  if (y * y + z * z < T(1e-24) * (a * a)) return b < a ? T(-b) : T(-a);
  // A round section's value, exactly, with the ellipse's first derivatives in a and b (a round
  // start of an elliptic fit needs them): the wall along the point's direction lies at
  // b cos^2 + a sin^2 of its angle from the minor axis, to first order in a - b, which is also
  // the distance's change along the normal. (Sampson's form below gives the same at a = b, at
  // about four times the cost under automatic differentiation: the round tube's steps spent a
  // third of their time in it.)
  if (value_of(a) == value_of(b)) {
    const T rho2 = y * y + z * z;
    return sqrt(rho2) - (b * y * y + a * z * z) / rho2;
  }
  T d = sampson(y, z, a, b);
  // corrected from the foot along the gradient's direction: the distance left from there
  const T gy = y / (b * b), gz = z / (a * a);
  const T norm = sqrt(gy * gy + gz * gz);
  return d + sampson(T(y - d * gy / norm), T(z - d * gz / norm), a, b);
}

} // namespace

std::vector<std::string> TubeTemplate::parameter_names() const {
  return with_pose_names({"radius_u", "radius_v"}, base);
}
Eigen::VectorXd TubeTemplate::parameters() const { return pack(params.pose, {params.radius_u, params.radius_v}, base); }
void TubeTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 8, "tube", base);
  params.radius_u = q[6];
  params.radius_v = q[7];
}
Vec3 TubeTemplate::point(const Sample& s) const { return tube_point<double>(parameters(), s); }
Vec3 TubeTemplate::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return with_jacobian<8>(
      parameters(), [&](const auto& q) { return tube_point<typename std::decay_t<decltype(q)>::Scalar>(q, s); }, J);
}
void TubeTemplate::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d, Eigen::MatrixXd* J) const {
  distances_with_jacobian<8>(
      parameters(), pts,
      [](const auto& l, const auto& q) {
        using T = typename std::decay_t<decltype(l)>::Scalar;
        return tube_distance<T>(l, q[0], q[1]);
      },
      d, J);
}
Layout TubeTemplate::layout(int n) const {
  check_density(n);
  const int angles = std::max(n, 3);
  Layout layout;
  // Wall: rows along s; around each row the angle t. Faces (t then s) face away from the axis.
  auto& wall = layout.inner;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < angles; ++j)
      wall.samples.push_back({0, -length / 2 + length * i / (n - 1), 2 * M_PI * j / angles, 0});
  const auto A = static_cast<std::uint32_t>(angles);
  for (std::uint32_t i = 0; i + 1 < static_cast<std::uint32_t>(n); ++i)
    for (std::uint32_t j = 0; j < A; ++j) {
      const std::uint32_t a = i * A + j, b = i * A + (j + 1) % A, c = (i + 1) * A + (j + 1) % A, d = (i + 1) * A + j;
      wall.faces.push_back({a, b, c});
      wall.faces.push_back({a, c, d});
    }
  // T^O: the disk at s = 0, normal along u.
  std::vector<std::pair<double, double>> around;
  for (int j = 0; j < angles; ++j) around.emplace_back(0.0, 2 * M_PI * j / angles);
  const int rings = std::max(2, n / 2 + 1);
  std::vector<double> w(static_cast<std::size_t>(rings));
  for (int j = 0; j < rings; ++j) w[j] = static_cast<double>(j) / (rings - 1);
  add_rings(layout.outer, 1, around, w, true, false);
  return layout;
}

// ---- the kind ---------------------------------------------------------------------------------

namespace {

// A tube is tracked (extend), not fitted in a region: it has no base patch, start or region edit.
class TubeKind final : public TemplateKind {
 public:
  TemplateType type() const override { return TemplateType::tube; }
  std::string name() const override { return "tube"; }
  const std::vector<ParameterSpec>& intrinsics() const override {
    static const std::vector<ParameterSpec> specs{{"radius_u", ParameterRole::extent},
                                                  {"radius_v", ParameterRole::extent}};
    return specs;
  }
  // "radius" scales the section (both semi-axes)
  std::vector<std::pair<std::string, std::vector<std::string>>> scale_aliases() const override {
    return {{"radius", {"radius_u", "radius_v"}}};
  }
  // a >= b: the major semi-axis along the normal
  void canonicalize(FeatureTemplate& t, bool) const override {
    ffit::canonicalize(static_cast<TubeTemplate&>(t).params);
  }
  bool fitted_in_region() const override { return false; }
  bool turns_freely() const override { return true; }
  bool turns_freely(const FeatureTemplate& t) const override {
    const TubeParams& p = static_cast<const TubeTemplate&>(t).params;
    return p.radius_u == p.radius_v;
  }
  // a segment's length is its own, not a patch's; its step is set by its mean radius
  double segment_length(const FeatureTemplate& t) const override { return static_cast<const TubeTemplate&>(t).length; }
  void set_segment_length(FeatureTemplate& t, double length) const override {
    static_cast<TubeTemplate&>(t).length = length;
  }
  double step_size(const FeatureTemplate& t) const override {
    return static_cast<const TubeTemplate&>(t).params.radius();
  }
  // the section at s = 0, walked clockwise about the axis so that rows of it joined along the
  // path face away from the axis
  Section section(const FeatureTemplate&, int count, double) const override {
    if (count < 3) throw InvalidArgument("a tube's cross-section needs at least 3 samples");
    Section out;
    out.closed = true;
    for (int k = 0; k < count; ++k) out.samples.push_back({0, 0.0, -2 * M_PI * k / count, 0});
    return out;
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<TubeTemplate>(TubeParams{pose, q[0], q[1]}, patch.length_x);
  }
};

} // namespace

const TemplateKind& tube_kind() {
  static const TubeKind kind;
  return kind;
}

void canonicalize(TubeParams& params) {
  if (params.radius_v <= params.radius_u) return;
  std::swap(params.radius_u, params.radius_v);
  Mat3 R = params.pose.matrix();
  const Vec3 n = R.col(2);
  R.col(2) = R.col(1); // n' = v, v' = n' x u = -n
  R.col(1) = -n;
  params.pose.rotation = rotation_vector(R);
}

} // namespace ffit
