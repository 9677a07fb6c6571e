// What the template types share: the base class's batch evaluations and digitizing, the
// similarity transform of a template, the patch frame, the canonical axes of an elliptic
// footprint, and the layouts and helpers of surface.h. Each type's surface and kind are in its
// own file (bump.cpp, ridge.cpp, hole.cpp, tube.cpp, step.cpp); the registry in registry.cpp.
#include "ffit/templates/templates.h"

#include <algorithm>
#include <cmath>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/parallel.h"
#include "surface.h"

namespace ffit {
namespace surface {

std::vector<std::string> with_pose_names(std::initializer_list<const char*> intrinsic, const Base& base) {
  std::vector<std::string> names{"center_x", "center_y", "center_z", "rotation_x", "rotation_y", "rotation_z"};
  for (const char* name : intrinsic) names.emplace_back(name);
  if (base_entries(base)) names.insert(names.end(), {"base_k1", "base_k2", "base_angle"});
  return names;
}

Eigen::VectorXd pack(const Pose& pose, std::initializer_list<double> intrinsic, const Base& base) {
  const int k = static_cast<int>(intrinsic.size());
  Eigen::VectorXd q(6 + k + base_entries(base));
  q.head<6>() << pose.center, pose.rotation;
  int i = 6;
  for (double x : intrinsic) q[i++] = x;
  if (base_entries(base)) q.tail<3>() << base.k1, base.k2, base.angle;
  return q;
}

Pose unpack_pose(const Eigen::VectorXd& q, int expected, const char* name, Base& base) {
  const int entries = expected + base_entries(base);
  if (q.size() != entries)
    throw InvalidArgument(std::string(name) + " on a " + to_string(base.type) + " takes " + std::to_string(entries) +
                          " parameters, got " + std::to_string(q.size()));
  if (base_entries(base)) {
    base.k1 = q[expected], base.k2 = q[expected + 1], base.angle = q[expected + 2];
    if (base.type == BaseType::sphere) base.k2 = base.k1, base.angle = 0; // held: one curvature
    if (base.type == BaseType::cylinder) base.k2 = 0;
  }
  return Pose{q.head<3>(), q.segment<3>(3)};
}

void check_density(int n) {
  if (n < 2) throw InvalidArgument("a template density must be at least 2, got " + std::to_string(n));
}

std::vector<double> uniform_positions(int n, double lo, double hi) {
  std::vector<double> x(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) x[i] = lo + (hi - lo) * i / (n - 1);
  return x;
}

// n positions over [lo, hi] that put about 60% of the intervals inside [mid - half, mid + half]
// (the feature), the rest spread over the flat surround in proportion to its length. With n = 5:
// lo, mid - half, mid, mid + half, hi.
std::vector<double> graded_positions(int n, double lo, double hi, double mid, double half) {
  const double margin = 0.02 * (hi - lo);
  const double a = std::clamp(mid - half, lo + margin, hi - 2 * margin);
  const double b = std::clamp(mid + half, a + margin, hi - margin);
  const int intervals = n - 1;
  if (intervals < 4 || b - a > 0.8 * (hi - lo)) return uniform_positions(n, lo, hi);
  int inside = std::max(2, static_cast<int>(std::lround(0.6 * intervals / 2)) * 2);
  inside = std::min(inside, intervals - 2);
  const int outside = intervals - inside;
  int left = static_cast<int>(std::lround(outside * (a - lo) / ((a - lo) + (hi - b))));
  left = std::clamp(left, 1, outside - 1);
  const int right = outside - left;
  std::vector<double> x(static_cast<std::size_t>(n));
  int k = 0;
  for (int i = 0; i < left; ++i) x[k++] = lo + (a - lo) * i / left;
  for (int i = 0; i < inside; ++i) x[k++] = a + (b - a) * i / inside;
  for (int i = 0; i <= right; ++i) x[k++] = b + (hi - b) * i / right;
  return x;
}

// A grid over (s_i, t_j), vertex (i, j) at index i * nt + j, faces oriented with e1 x e2.
PartLayout grid_layout(const std::vector<double>& s, const std::vector<double>& t) {
  PartLayout part;
  const auto ns = static_cast<std::uint32_t>(s.size()), nt = static_cast<std::uint32_t>(t.size());
  for (double si : s)
    for (double tj : t) part.samples.push_back({0, si, tj, 0});
  for (std::uint32_t i = 0; i + 1 < ns; ++i)
    for (std::uint32_t j = 0; j + 1 < nt; ++j) {
      const std::uint32_t a = i * nt + j, b = (i + 1) * nt + j, c = (i + 1) * nt + j + 1, d = i * nt + j + 1;
      part.faces.push_back({a, b, c});
      part.faces.push_back({a, c, d});
    }
  return part;
}

InPatch in_patch(const Patch& patch, const Pose& pose) {
  const PatchFrame f = patch_frame(patch, pose);
  const Vec3 d = pose.center - f.c;
  const Vec3 u = pose.axis();
  return {d.dot(f.e1), d.dot(f.e2), u.dot(f.e1), u.dot(f.e2)};
}

// Rings of `directions.size()` samples (closed around), `rows` rows from row 0 outward; faces
// oriented so that (outward x around) is the part's normal side (reversed with `flip`).
void add_rings(PartLayout& part, int piece, const std::vector<std::pair<double, double>>& directions,
               const std::vector<double>& w, bool center_vertex, bool flip) {
  const auto K = static_cast<std::uint32_t>(directions.size());
  const auto base = static_cast<std::uint32_t>(part.samples.size());
  std::uint32_t first_ring = base;
  if (center_vertex) {
    part.samples.push_back({piece, directions[0].first, directions[0].second, 0.0});
    first_ring = base + 1;
  }
  const std::size_t start = center_vertex ? 1 : 0;
  for (std::size_t j = start; j < w.size(); ++j)
    for (const auto& [s, t] : directions) part.samples.push_back({piece, s, t, w[j]});
  auto id = [&](std::size_t row, std::uint32_t k) {
    return first_ring + static_cast<std::uint32_t>(row - start) * K + (k % K);
  };
  auto tri = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    part.faces.push_back(flip ? Face{a, c, b} : Face{a, b, c});
  };
  if (center_vertex)
    for (std::uint32_t k = 0; k < K; ++k) tri(base, id(1, k), id(1, k + 1));
  for (std::size_t j = start; j + 1 < w.size(); ++j)
    for (std::uint32_t k = 0; k < K; ++k) {
      tri(id(j, k), id(j + 1, k), id(j + 1, k + 1));
      tri(id(j, k), id(j + 1, k + 1), id(j, k + 1));
    }
}

void flip_normal(Pose& pose) {
  Mat3 R = pose.matrix();
  R.col(1) = -R.col(1), R.col(2) = -R.col(2);
  pose.rotation = rotation_vector(R);
}

void center_line_feature(Pose& pose, const Patch& patch, bool slide) {
  const PatchFrame f = patch_frame(patch, pose);
  if (slide) pose.center += (f.c - pose.center).dot(pose.axis()) * pose.axis();
  Mat3 R = pose.matrix();
  Eigen::Index largest = 0;
  R.col(0).cwiseAbs().maxCoeff(&largest);
  if (R(largest, 0) < 0) R.col(0) = -R.col(0), R.col(1) = -R.col(1), pose.rotation = rotation_vector(R);
}

Layout band_layout(int n, const Patch& patch, const Pose& pose, double w) {
  check_density(n);
  const InPatch at = in_patch(patch, pose);
  const double X = patch.length_x / 2, Y = patch.length_y / 2;
  const bool along_s = std::abs(at.cos_a) >= std::abs(at.sin_a); // the feature runs mostly along s
  const double c = along_s ? std::abs(at.cos_a) : std::abs(at.sin_a);
  const double slope = along_s ? at.sin_a / at.cos_a : at.cos_a / at.sin_a;
  const double span = (along_s ? X : Y) * std::abs(slope) + w / c;
  const double mid = along_s ? at.t - slope * at.s : at.s - slope * at.t;
  std::vector<double> s = along_s ? uniform_positions(n, -X, X) : graded_positions(n, -X, X, mid, span);
  std::vector<double> t = along_s ? graded_positions(n, -Y, Y, mid, span) : uniform_positions(n, -Y, Y);
  return {grid_layout(s, t), {}};
}

Section band_section(int count, double extent, double w) {
  if (count < 2) throw InvalidArgument("a cross-section needs at least 2 samples");
  Section out;
  for (int k = 0; k < count; ++k) out.samples.push_back({0, 0.0, extent * w * (-1 + 2.0 * k / (count - 1)), 0});
  return out;
}

std::vector<Vec3> band_border(const Pose& pose, const Base& base, double w, double z_low, double z_high, int count) {
  std::vector<Vec3> out;
  const int side = std::max(count / 2, 1);
  for (int k = 0; k < side; ++k) {
    const double x = side == 1 ? 0.0 : w * (-1 + 2.0 * k / (side - 1));
    out.push_back(pose.to_world(lifted(base, Vec3(x, -w, z_low))));
    out.push_back(pose.to_world(lifted(base, Vec3(x, w, z_high))));
  }
  return out;
}

std::vector<double> part_weights(const FeatureTemplate& t, const PartLayout& part) {
  std::vector<Vec3> points;
  t.points(part.samples, points);
  std::vector<double> w(points.size(), 0.0);
  for (const Face& f : part.faces) {
    const Vec3 &a = points[f[0]], &b = points[f[1]], &c = points[f[2]];
    const double third = 0.5 * (b - a).cross(c - a).norm() / 3;
    for (std::uint32_t v : f) w[v] += third;
  }
  double total = 0;
  for (double x : w) total += x;
  if (total > 0)
    for (double& x : w) x /= total;
  return w;
}

} // namespace surface

namespace {

using namespace surface;

Mesh build_mesh(const FeatureTemplate& tmpl, const PartLayout& part) {
  Mesh mesh;
  mesh.reserve(static_cast<Mesh::size_type>(part.samples.size()), 0, static_cast<Mesh::size_type>(part.faces.size()));
  std::vector<Vec3> points;
  tmpl.points(part.samples, points);
  for (const Vec3& p : points) mesh.add_vertex(to_point(p));
  for (const Face& f : part.faces)
    mesh.add_face(Mesh::Vertex_index(f[0]), Mesh::Vertex_index(f[1]), Mesh::Vertex_index(f[2]));
  return mesh;
}

} // namespace

std::unique_ptr<FeatureTemplate> transformed(const FeatureTemplate& t, const Mat3& R, const Vec3& o, double s) {
  auto out = t.clone();
  Eigen::VectorXd q = t.parameters();
  q.head<3>() = o + s * R * q.head<3>();
  q.segment<3>(3) = rotation_vector(R * rotation_matrix(q.segment<3>(3)));
  const Eigen::Index b = base_entries(t.base);
  q.segment(6, q.size() - 6 - b) *= s;
  if (b) q.segment<2>(q.size() - 3) /= s; // curvatures; the base's angle is the frame's
  out->set_parameters(q);
  out->move_support(R, o, s);
  return out;
}

std::unique_ptr<FeatureTemplate> to_frame(const FeatureTemplate& t, const Vec3& offset, double scale) {
  const double inverse = 1 / scale;
  if (std::isfinite(inverse)) return transformed(t, Mat3::Identity(), -offset / scale, inverse);
  const double half = 1 / std::sqrt(scale);
  const std::unique_ptr<FeatureTemplate> moved = transformed(t, Mat3::Identity(), -offset, 1);
  return transformed(*transformed(*moved, Mat3::Identity(), Vec3::Zero(), half), Mat3::Identity(), Vec3::Zero(), half);
}

Digitized digitize_in_frame(const FeatureTemplate& t, int density, const std::vector<Point>& points) {
  const Frame frame = working_frame(points);
  if (frame.identity()) return t.digitize(density);
  Digitized d = to_frame(t, frame.offset, frame.scale)->digitize(density);
  for (Mesh* part : {&d.inner, &d.outer})
    for (const auto v : part->vertices()) part->point(v) = to_point(frame.to_world(to_eigen(part->point(v))));
  return d;
}

void FeatureTemplate::move_support(const Mat3& R, const Vec3& o, double s) {
  if (Patch* p = base_patch()) {
    p->center = o + s * R * p->center;
    p->reference = R * p->reference;
    p->length_x *= s, p->length_y *= s;
  }
}

double profile(double t) { return profile_sq<double>(t * t); }

std::string to_string(BaseType type) {
  switch (type) {
    case BaseType::plane:
      return "plane";
    case BaseType::cylinder:
      return "cylinder";
    case BaseType::sphere:
      return "sphere";
    case BaseType::quadric:
      return "quadric";
  }
  return "plane";
}

BaseType base_type_from_string(const std::string& name) {
  for (BaseType t : {BaseType::plane, BaseType::cylinder, BaseType::sphere, BaseType::quadric})
    if (to_string(t) == name) return t;
  throw InvalidArgument("unknown base '" + name + "' (expected plane, cylinder, sphere or quadric)");
}

double base_height(const Base& base, double x, double y, double* slope_x, double* slope_y) {
  double f, fx, fy;
  base_field<double>(base.type, base.k1, base.k2, base.angle, x, y, f, fx, fy);
  if (slope_x) *slope_x = fx;
  if (slope_y) *slope_y = fy;
  return f;
}

void base_distances(const Pose& pose, const Base& base, const std::vector<Vec3>& points, Eigen::VectorXd& d,
                    Eigen::MatrixXd* J) {
  Eigen::VectorXd q(9);
  q << pose.center, pose.rotation, base.k1, base.k2, base.angle;
  distances_with_jacobian<9>(
      q, points,
      [type = base.type](const auto& l, const auto& k) {
        using T = typename std::decay_t<decltype(l)>::Scalar;
        return height_field_distance<T>(
            l, plus_base<T>(type, k, 0, [](const T&, const T&, T& f, T& fx, T& fy) { f = fx = fy = T(0); }));
      },
      d, J);
}

Pose surface::move_on_base(const Pose& pose, Base& base, double sx, double sy, const Vec3& axis) {
  double fx = 0, fy = 0;
  const double z = base_height(base, sx, sy, &fx, &fy);
  const Mat3 R = pose.matrix();
  const Vec3 normal = R * Vec3(-fx, -fy, 1).normalized();
  Vec3 a = axis - axis.dot(normal) * normal;
  if (a.norm() < 1e-12) a = any_perpendicular(normal);
  const Pose moved = Pose::from_axes(pose.to_world(Vec3(sx, sy, z)), normal, a);
  if (base.type != BaseType::plane) {
    Vec3 d = R * Vec3(std::cos(base.angle), std::sin(base.angle), 0);
    d -= d.dot(normal) * normal;
    base.angle = base.type == BaseType::sphere ? 0.0 : std::atan2(d.dot(moved.v()), d.dot(moved.axis()));
  }
  return moved;
}

Vec3 lifted(const Base& base, const Vec3& l) { return Vec3(l.x(), l.y(), l.z() + base_height(base, l.x(), l.y())); }
double above_base(const Base& base, const Vec3& l) { return l.z() - base_height(base, l.x(), l.y()); }

PatchFrame patch_frame(const Patch& patch, const Pose& pose) {
  const Mat3 R = pose.matrix();
  const PatchFrameT<double> f = patch_frame_t(patch, PoseT<double>{pose.center, R.col(0), R.col(1), R.col(2)});
  return {f.c, f.e1, f.e2};
}

void FeatureTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out, Eigen::MatrixXd& J) const {
  out.resize(samples.size());
  J.resize(3 * static_cast<Eigen::Index>(samples.size()), static_cast<Eigen::Index>(parameters().size()));
  Eigen::Matrix3Xd Ji;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    out[i] = point(samples[i], Ji);
    J.middleRows<3>(3 * static_cast<Eigen::Index>(i)) = Ji;
  }
}

void FeatureTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out) const {
  out.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) out[i] = point(samples[i]);
}

Digitized FeatureTemplate::digitize(const Layout& layout) const {
  Digitized d;
  d.inner = build_mesh(*this, layout.inner);
  d.outer = build_mesh(*this, layout.outer);
  d.layout = layout;
  return d;
}

} // namespace ffit
