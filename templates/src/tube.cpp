// The tube instance of TEMPLATES.md: its surface, its kind.
//
// Domain coordinates: piece 0 (T^I wall): s axial in [-l/2, l/2], t angle (radians); piece 1
// (T^O disk): t angle, w in [0, 1] from the axis to 0.8 r.
#include "ffit/templates/kind.h"

#include "ffit/kernel/error.h"
#include "surface.h"

namespace ffit {
namespace {

using namespace surface;

template <class T, class Q> V3<T> tube_point(const Q& q, const Sample& smp) {
  using std::cos;
  using std::sin;
  const PoseT<T> p = pose_t<T>(q);
  const T r = q[6];
  if (smp.piece == 0) return p.o + T(smp.s) * p.u + (r * cos(smp.t)) * p.v + (r * sin(smp.t)) * p.n;
  return p.o + (T(0.8) * r * T(smp.w)) * (cos(smp.t) * p.v + sin(smp.t) * p.n);
}

template <class T> T tube_distance(const V3<T>& l, const T& r) {
  using std::sqrt;
  return sqrt(l.y() * l.y() + l.z() * l.z() + T(1e-300)) - r;
}

} // namespace

std::vector<std::string> TubeTemplate::parameter_names() const { return with_pose_names({"radius"}, base); }
Eigen::VectorXd TubeTemplate::parameters() const { return pack(params.pose, {params.radius}, base); }
void TubeTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 7, "tube", base);
  params.radius = q[6];
}
Vec3 TubeTemplate::point(const Sample& s) const { return tube_point<double>(parameters(), s); }
Vec3 TubeTemplate::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return with_jacobian<7>(parameters(), [&](const auto& q) {
    return tube_point<typename std::decay_t<decltype(q)>::Scalar>(q, s);
  }, J);
}
void TubeTemplate::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d, Eigen::MatrixXd* J) const {
  distances_with_jacobian<7>(parameters(), pts, [](const auto& l, const auto& q) {
    using T = typename std::decay_t<decltype(l)>::Scalar;
    return tube_distance<T>(l, q[0]);
  }, d, J);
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
      const std::uint32_t a = i * A + j, b = i * A + (j + 1) % A, c = (i + 1) * A + (j + 1) % A,
                          d = (i + 1) * A + j;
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
    static const std::vector<ParameterSpec> specs{{"radius", ParameterRole::extent}};
    return specs;
  }
  bool fitted_in_region() const override { return false; }
  bool turns_freely() const override { return true; }
  // the circle at s = 0, walked clockwise about the axis so that rows of it joined along the
  // path face away from the axis
  Section section(const FeatureTemplate&, int count, double) const override {
    if (count < 3) throw InvalidArgument("a tube's cross-section needs at least 3 samples");
    Section out;
    out.closed = true;
    for (int k = 0; k < count; ++k) out.samples.push_back({0, 0.0, -2 * M_PI * k / count, 0});
    return out;
  }
  std::unique_ptr<FeatureTemplate> make(const Pose& pose, const Eigen::VectorXd& q, const Patch& patch) const override {
    return std::make_unique<TubeTemplate>(TubeParams{pose, q[0]}, patch.length_x);
  }
};

} // namespace

const TemplateKind& tube_kind() {
  static const TubeKind kind;
  return kind;
}

} // namespace ffit
