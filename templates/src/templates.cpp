// The four templates of TEMPLATES.md. Every surface formula is written once, generic in its
// scalar type, and evaluated with `double` for positions and with Eigen's forward-mode
// AutoDiffScalar for exact parameter derivatives.
//
// Domain coordinates per piece:
//   bump, ridge  piece 0: (s, t) patch coordinates.
//   hole         piece 0 (T^I ring):  (s, t) a point S on the patch boundary, w in [0, 1] from
//                                     the rim E (w = 0) to S (w = 1) along the ray o -> S;
//                piece 1 (T^I wall):  (s, t) as above, w in [0, 1] from the rim down to depth d;
//                piece 2 (T^O disk):  (s, t) as above, w in [0, 1] from o (w = 0) to the rim.
//   tube         piece 0 (T^I wall):  s axial in [-l/2, l/2], t angle (radians);
//                piece 1 (T^O disk):  t angle, w in [0, 1] from the axis to 0.8 r.
#include "ffit/templates/templates.h"

#include <algorithm>
#include <cmath>

#include <unsupported/Eigen/AutoDiff>

#include "ffit/kernel/error.h"
#include "ffit/kernel/parallel.h"

namespace ffit {
namespace {

template <class T> using V3 = Eigen::Matrix<T, 3, 1>;
template <class T> using M3 = Eigen::Matrix<T, 3, 3>;

inline double value_of(double x) { return x; }
template <class D> double value_of(const Eigen::AutoDiffScalar<D>& x) { return x.value(); }

template <class T> M3<T> skew_t(const V3<T>& a) {
  M3<T> K;
  K << T(0), -a.z(), a.y(), a.z(), T(0), -a.x(), -a.y(), a.x(), T(0);
  return K;
}

// Rodrigues' formula; the truncated series near the identity keeps the derivative finite there.
template <class T> M3<T> rotation_t(const V3<T>& w) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T t2 = w.squaredNorm();
  const M3<T> K = skew_t(w);
  const M3<T> I = M3<T>::Identity();
  if (value_of(t2) < 1e-16) return I + K + T(0.5) * K * K;
  const T t = sqrt(t2);
  return I + (sin(t) / t) * K + ((T(1) - cos(t)) / t2) * K * K;
}

// The pose part of a parameter vector: q[0..2] center, q[3..5] rotation vector.
template <class T> struct PoseT {
  V3<T> o, u, v, n;
};
template <class T, class Q> PoseT<T> pose_t(const Q& q) {
  const V3<T> o(q[0], q[1], q[2]);
  const M3<T> R = rotation_t<T>(V3<T>(q[3], q[4], q[5]));
  return {o, R.col(0), R.col(1), R.col(2)};
}

// The base-plane frame of the patch at a pose (see PatchFrame).
template <class T> struct PatchFrameT {
  V3<T> c, e1, e2;
};
template <class T> PatchFrameT<T> patch_frame_t(const Patch& patch, const PoseT<T>& p) {
  using std::sqrt;
  const V3<T> ref = patch.reference.cast<T>();
  V3<T> e1 = ref - ref.dot(p.n) * p.n;
  T len = sqrt(e1.squaredNorm());
  if (value_of(len) < 1e-9) { // reference along the normal: any in-plane direction
    const Vec3 fallback = any_perpendicular(Vec3(value_of(p.n.x()), value_of(p.n.y()), value_of(p.n.z())));
    e1 = fallback.cast<T>();
    len = T(1);
  }
  e1 /= len;
  const V3<T> e2 = p.n.cross(e1);
  const V3<T> pc = patch.center.cast<T>();
  const V3<T> c = pc - (pc - p.o).dot(p.n) * p.n;
  return {c, e1, e2};
}

// phi as a function of t^2, so that no square root is needed.
template <class T> T profile_sq(const T& t2) {
  if (value_of(t2) >= 1.0) return T(0);
  const T a = T(1) - t2;
  return a * a * a;
}

// The pose and the patch frame: what every sample of a bump, ridge or hole shares.
template <class T> struct FrameT {
  PoseT<T> p;
  PatchFrameT<T> f;
};
template <class T, class Q> FrameT<T> frame_t(const Q& q, const Patch& patch) {
  const PoseT<T> p = pose_t<T>(q);
  return {p, patch_frame_t(patch, p)};
}

template <class T, class Q> V3<T> bump_point(const Q& q, const FrameT<T>& fr, const Sample& smp) {
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> b = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  const V3<T> d = b - p.o;
  const T x = d.dot(p.u) / q[7], y = d.dot(p.v) / q[8];
  return b + (q[6] * profile_sq<T>(x * x + y * y)) * p.n;
}

template <class T, class Q> V3<T> ridge_point(const Q& q, const FrameT<T>& fr, const Sample& smp) {
  const PoseT<T>& p = fr.p;
  const PatchFrameT<T>& f = fr.f;
  const V3<T> b = f.c + T(smp.s) * f.e1 + T(smp.t) * f.e2;
  const T y = (b - p.o).dot(p.v) / q[7];
  return b + (q[6] * profile_sq<T>(y * y)) * p.n;
}

template <class T, class Q> V3<T> hole_point(const Q& q, const FrameT<T>& fr, const Sample& smp) {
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
  case 0: return E + T(smp.w) * (S - E);
  case 1: return E - (T(smp.w) * q[8]) * p.n;
  default: return p.o + (T(smp.w) * rim) * dir;
  }
}

template <class T, class Q> V3<T> bump_point(const Q& q, const Patch& patch, const Sample& smp) {
  return bump_point<T>(q, frame_t<T>(q, patch), smp);
}
template <class T, class Q> V3<T> ridge_point(const Q& q, const Patch& patch, const Sample& smp) {
  return ridge_point<T>(q, frame_t<T>(q, patch), smp);
}
template <class T, class Q> V3<T> hole_point(const Q& q, const Patch& patch, const Sample& smp) {
  return hole_point<T>(q, frame_t<T>(q, patch), smp);
}

template <class T, class Q> V3<T> tube_point(const Q& q, const Sample& smp) {
  using std::cos;
  using std::sin;
  const PoseT<T> p = pose_t<T>(q);
  const T r = q[6];
  if (smp.piece == 0) return p.o + T(smp.s) * p.u + (r * cos(smp.t)) * p.v + (r * sin(smp.t)) * p.n;
  return p.o + (T(0.8) * r * T(smp.w)) * (cos(smp.t) * p.v + sin(smp.t) * p.n);
}

// ---- first-order distances from a data point to T^I (local coordinates l = R^T (p - o)) -------

// Signed distance from local point l to the height field z = f(x, y) (`field(x, y, f, fx, fy)`
// returns f and its slopes): the foot point by two Gauss-Newton steps from the vertical
// projection (second-order accurate where the surface curves; the plain first-order distance is
// biased on a curved top by about noise^2 * curvature / 2), signed by the side of the surface.
// The steps are differentiated too, so the derivatives are exactly those of this value. (Holding
// the foot fixed and differentiating only the last distance, by the envelope theorem, is right
// only where the foot has converged: beyond a curved top's center of curvature it does not,
// and the derivatives were off by up to 100%.)
template <class T, class Field> T height_field_distance(const V3<T>& l, Field field) {
  using std::sqrt;
  T x = l.x(), y = l.y();
  for (int step = 0; step < 2; ++step) {
    T h, hx, hy;
    field(x, y, h, hx, hy);
    const T rz = h - l.z();
    const T g0 = (x - l.x()) + hx * rz, g1 = (y - l.y()) + hy * rz; // J^T r
    const T a = T(1) + hx * hx, b = hx * hy, c = T(1) + hy * hy;     // J^T J
    const T det = a * c - b * b;
    x -= (c * g0 - b * g1) / det;
    y -= (a * g1 - b * g0) / det;
  }
  T h, hx, hy;
  field(x, y, h, hx, hy);
  const T dx = l.x() - x, dy = l.y() - y, dz = l.z() - h;
  const T d = sqrt(dx * dx + dy * dy + dz * dz + T(1e-300));
  return value_of(dz) >= 0 ? d : -d;
}

// z = h phi(rho) of the bump and its slopes, in any scalar type S.
template <class S> void bump_field(const S& h, const S& a, const S& b, const S& x, const S& y, S& f, S& fx, S& fy) {
  const S u = x / a, v = y / b;
  const S r2 = u * u + v * v;
  if (value_of(r2) >= 1.0) {
    f = fx = fy = S(0);
    return;
  }
  const S g = S(1) - r2;
  f = h * g * g * g;
  const S k = S(-6) * h * g * g; // d f / d(r2); d(r2)/dx = 2 u / a
  fx = k * u / a, fy = k * v / b;
}

// z = h phi(y / w) of the ridge and its slopes.
template <class S> void ridge_field(const S& h, const S& w, const S& y, S& f, S& fx, S& fy) {
  const S v = y / w;
  fx = S(0);
  if (value_of(v * v) >= 1.0) {
    f = fy = S(0);
    return;
  }
  const S g = S(1) - v * v;
  f = h * g * g * g;
  fy = S(-6) * h * g * g * v / w;
}

template <class T> T bump_distance(const V3<T>& l, const T& h, const T& a, const T& b) {
  return height_field_distance<T>(l, [&](const T& x, const T& y, T& f, T& fx, T& fy) { bump_field<T>(h, a, b, x, y, f, fx, fy); });
}

template <class T> T ridge_distance(const V3<T>& l, const T& h, const T& w) {
  return height_field_distance<T>(l, [&](const T&, const T& y, T& f, T& fx, T& fy) { ridge_field<T>(h, w, y, f, fx, fy); });
}

// Unsigned: the plate z = 0 outside the ellipse; inside it the rim (and the wall down to depth).
template <class T> T hole_distance(const V3<T>& l, const T& a, const T& b, const T& depth) {
  using std::sqrt;
  const T x = l.x() / a, y = l.y() / b;
  const T r2 = x * x + y * y;
  const T rho = sqrt(r2 + T(1e-300));
  // horizontal distance to the rim along the ray from the center, to first order
  const T horizontal = sqrt(l.x() * l.x() + l.y() * l.y() + T(1e-300)) * (T(1) - T(1) / rho);
  const T dz_wall = value_of(l.z()) > 0 ? l.z() : (value_of(l.z()) < -value_of(depth) ? l.z() + depth : T(0));
  const T to_wall = sqrt(horizontal * horizontal + dz_wall * dz_wall + T(1e-300));
  if (value_of(r2) >= 1.0) { // over the plate: the plate, or the wall for points below it
    const T up = l.z() < T(0) ? -l.z() : l.z();
    return value_of(to_wall) < value_of(up) ? to_wall : up;
  }
  return to_wall;
}

template <class T> T tube_distance(const V3<T>& l, const T& r) {
  using std::sqrt;
  return sqrt(l.y() * l.y() + l.z() * l.z() + T(1e-300)) - r;
}

// Distances of all points and their N-parameter Jacobian (N = 6 pose + the intrinsics). The
// pose is differentiated once per call: the distance `f(l, q)` sees the point's local
// coordinates `l = R^T (p - o)` and is differentiated by automatic differentiation in l and the
// N - 6 intrinsics only; the chain rule gives the pose columns, `dd/do = -R dd/dl` and
// `dd/dw_j = dd/dl . (dR^T/dw_j (p - o))`. (Differentiating all N through the pose per point
// cost about twice as much.)
template <int N, class F>
void distances_with_jacobian(const Eigen::VectorXd& q0, const std::vector<Vec3>& points, F f, Eigen::VectorXd& d,
                             Eigen::MatrixXd* J) {
  d.resize(static_cast<Eigen::Index>(points.size()));
  const PoseT<double> p = pose_t<double>(q0);
  M3<double> Rt;
  Rt.row(0) = p.u.transpose(), Rt.row(1) = p.v.transpose(), Rt.row(2) = p.n.transpose();
  if (!J) {
    const Eigen::Matrix<double, N - 6, 1> intrinsic = q0.tail<N - 6>();
    parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) d[static_cast<Eigen::Index>(i)] = f(V3<double>(Rt * (points[i] - p.o)), intrinsic);
    });
    return;
  }
  // dR^T / dw_j, exactly, by differentiating the rotation in its three parameters
  using AD3 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 3, 1>>;
  const M3<AD3> R3 = rotation_t<AD3>(V3<AD3>(AD3(q0[3], 3, 0), AD3(q0[4], 3, 1), AD3(q0[5], 3, 2)));
  M3<double> dRt[3];
  for (int j = 0; j < 3; ++j)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) dRt[j](r, c) = R3(c, r).derivatives()[j];
  constexpr int K = N - 6;
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 3 + K, 1>>;
  Eigen::Matrix<AD, K, 1> q;
  for (int k = 0; k < K; ++k) q[k] = AD(q0[6 + k], 3 + K, 3 + k);
  J->resize(static_cast<Eigen::Index>(points.size()), N);
  // one row per point: the points are independent, in parallel
  parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 x = points[i] - p.o;
      const Vec3 l = Rt * x;
      const V3<AD> la(AD(l.x(), 3 + K, 0), AD(l.y(), 3 + K, 1), AD(l.z(), 3 + K, 2));
      const AD value = f(la, q);
      const Eigen::Index row = static_cast<Eigen::Index>(i);
      d[row] = value.value();
      const Vec3 gl = value.derivatives().template head<3>();
      J->row(row).head<3>() = -(Rt.transpose() * gl).transpose();
      for (int j = 0; j < 3; ++j) (*J)(row, 3 + j) = gl.dot(dRt[j] * x);
      J->row(row).tail<K>() = value.derivatives().template tail<K>().transpose();
    }
  });
}

// Evaluates `f(q)` with forward automatic differentiation: the value and the 3 x N Jacobian.
template <int N, class F> Vec3 with_jacobian(const Eigen::VectorXd& q0, F f, Eigen::Matrix3Xd& J) {
  using Deriv = Eigen::Matrix<double, N, 1>;
  using AD = Eigen::AutoDiffScalar<Deriv>;
  Eigen::Matrix<AD, N, 1> q;
  for (int i = 0; i < N; ++i) q[i] = AD(q0[i], N, i);
  const V3<AD> p = f(q);
  J.resize(3, N);
  Vec3 value;
  for (int r = 0; r < 3; ++r) {
    value[r] = p[r].value();
    J.row(r) = p[r].derivatives().transpose();
  }
  return value;
}

// `with_jacobian` for many samples of a patch template: the frame (pose and patch frame, the
// costly part: a rotation and a projection in N-dimensional dual numbers) once, then
// `f(q, frame, sample)` per sample.
template <int N, class F>
void patch_points_with_jacobian(const Eigen::VectorXd& q0, const Patch& patch, const std::vector<Sample>& samples, F f,
                                std::vector<Vec3>& out, Eigen::MatrixXd& J) {
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, N, 1>>;
  Eigen::Matrix<AD, N, 1> q;
  for (int i = 0; i < N; ++i) q[i] = AD(q0[i], N, i);
  const FrameT<AD> frame = frame_t<AD>(q, patch);
  out.resize(samples.size());
  J.resize(3 * static_cast<Eigen::Index>(samples.size()), N);
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const V3<AD> p = f(q, frame, samples[i]);
    for (int r = 0; r < 3; ++r) {
      out[i][r] = p[r].value();
      J.row(3 * static_cast<Eigen::Index>(i) + r) = p[r].derivatives().transpose();
    }
  }
}

std::vector<std::string> with_pose_names(std::initializer_list<const char*> intrinsic) {
  std::vector<std::string> names{"center_x", "center_y", "center_z", "rotation_x", "rotation_y", "rotation_z"};
  for (const char* name : intrinsic) names.emplace_back(name);
  return names;
}

Eigen::VectorXd pack(const Pose& pose, std::initializer_list<double> intrinsic) {
  Eigen::VectorXd q(6 + static_cast<int>(intrinsic.size()));
  q << pose.center, pose.rotation, Eigen::VectorXd::Zero(static_cast<int>(intrinsic.size()));
  int i = 6;
  for (double x : intrinsic) q[i++] = x;
  return q;
}

Pose unpack_pose(const Eigen::VectorXd& q, int expected, const char* name) {
  if (q.size() != expected)
    throw InvalidArgument(std::string(name) + " takes " + std::to_string(expected) + " parameters, got " +
                          std::to_string(q.size()));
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

// The patch coordinates of the feature's center and the angle of its axis in the patch frame.
struct InPatch {
  double s, t, cos_a, sin_a;
};
InPatch in_patch(const Patch& patch, const Pose& pose) {
  const PatchFrame f = patch_frame(patch, pose);
  const Vec3 d = pose.center - f.c;
  const Vec3 u = pose.axis();
  return {d.dot(f.e1), d.dot(f.e2), u.dot(f.e1), u.dot(f.e2)};
}

Mesh build_mesh(const FeatureTemplate& tmpl, const PartLayout& part) {
  Mesh mesh;
  mesh.reserve(static_cast<Mesh::size_type>(part.samples.size()), 0,
               static_cast<Mesh::size_type>(part.faces.size()));
  std::vector<Vec3> points;
  tmpl.points(part.samples, points);
  for (const Vec3& p : points) mesh.add_vertex(to_point(p));
  for (const Face& f : part.faces)
    mesh.add_face(Mesh::Vertex_index(f[0]), Mesh::Vertex_index(f[1]), Mesh::Vertex_index(f[2]));
  return mesh;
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

} // namespace

std::unique_ptr<FeatureTemplate> transformed(const FeatureTemplate& t, const Mat3& R, const Vec3& o, double s) {
  auto out = t.clone();
  Eigen::VectorXd q = t.parameters();
  q.head<3>() = o + s * R * q.head<3>();
  q.segment<3>(3) = rotation_vector(R * rotation_matrix(q.segment<3>(3)));
  q.tail(q.size() - 6) *= s;
  out->set_parameters(q);
  if (Patch* p = out->base_patch()) {
    p->center = o + s * R * p->center;
    p->reference = R * p->reference;
    p->length_x *= s, p->length_y *= s;
  }
  if (auto* tube = dynamic_cast<TubeTemplate*>(out.get())) tube->length *= s;
  return out;
}

std::string to_string(TemplateType type) {
  switch (type) {
  case TemplateType::bump: return "bump";
  case TemplateType::ridge: return "ridge";
  case TemplateType::hole: return "hole";
  case TemplateType::tube: return "tube";
  }
  return "unknown";
}

TemplateType template_type_from_string(const std::string& name) {
  for (TemplateType t : {TemplateType::bump, TemplateType::ridge, TemplateType::hole, TemplateType::tube})
    if (name == to_string(t)) return t;
  throw InvalidArgument("unknown template '" + name + "' (expected bump, ridge, hole or tube)");
}

double profile(double t) { return profile_sq<double>(t * t); }

PatchFrame patch_frame(const Patch& patch, const Pose& pose) {
  const Mat3 R = pose.matrix();
  const PatchFrameT<double> f = patch_frame_t(patch, PoseT<double>{pose.center, R.col(0), R.col(1), R.col(2)});
  return {f.c, f.e1, f.e2};
}

namespace {
template <class P> void canonicalize_axes(P& params) {
  Mat3 R = params.pose.matrix();
  if (params.radius_v > params.radius_u) {
    std::swap(params.radius_u, params.radius_v);
    const Vec3 u = R.col(0);
    R.col(0) = R.col(1); // u' = v, v' = n x u' = -u
    R.col(1) = -u;
  }
  const Vec3 u = R.col(0);
  Eigen::Index largest = 0;
  u.cwiseAbs().maxCoeff(&largest);
  if (u[largest] < 0) {
    R.col(0) = -R.col(0);
    R.col(1) = -R.col(1);
  }
  params.pose.rotation = rotation_vector(R);
}
} // namespace

void canonicalize(BumpParams& params) { canonicalize_axes(params); }
void canonicalize(HoleParams& params) { canonicalize_axes(params); }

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

// ---- bump -------------------------------------------------------------------------------------

std::vector<std::string> BumpTemplate::parameter_names() const {
  return with_pose_names({"height", "radius_u", "radius_v"});
}
Eigen::VectorXd BumpTemplate::parameters() const {
  return pack(params.pose, {params.height, params.radius_u, params.radius_v});
}
void BumpTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 9, "bump");
  params.height = q[6], params.radius_u = q[7], params.radius_v = q[8];
}
Vec3 BumpTemplate::point(const Sample& s) const {
  return bump_point<double>(parameters(), patch, s);
}
Vec3 BumpTemplate::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return with_jacobian<9>(parameters(), [&](const auto& q) {
    return bump_point<typename std::decay_t<decltype(q)>::Scalar>(q, patch, s);
  }, J);
}
void BumpTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out, Eigen::MatrixXd& J) const {
  patch_points_with_jacobian<9>(parameters(), patch, samples, [](const auto& q, const auto& frame, const Sample& s) {
    using T = typename std::decay_t<decltype(q)>::Scalar;
    return bump_point<T>(q, frame, s);
  }, out, J);
}
void BumpTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out) const {
  const Eigen::VectorXd q = parameters();
  const FrameT<double> frame = frame_t<double>(q, patch);
  out.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) out[i] = bump_point<double>(q, frame, samples[i]);
}
void BumpTemplate::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d, Eigen::MatrixXd* J) const {
  distances_with_jacobian<9>(parameters(), pts, [](const auto& l, const auto& q) {
    using T = typename std::decay_t<decltype(l)>::Scalar;
    return bump_distance<T>(l, q[0], q[1], q[2]);
  }, d, J);
}
Layout BumpTemplate::layout(int n) const {
  check_density(n);
  const InPatch at = in_patch(patch, params.pose);
  const double a = params.radius_u, b = params.radius_v;
  const double ex = std::sqrt(a * a * at.cos_a * at.cos_a + b * b * at.sin_a * at.sin_a);
  const double ey = std::sqrt(a * a * at.sin_a * at.sin_a + b * b * at.cos_a * at.cos_a);
  const double X = patch.length_x / 2, Y = patch.length_y / 2;
  return {grid_layout(graded_positions(n, -X, X, at.s, ex), graded_positions(n, -Y, Y, at.t, ey)), {}};
}

// ---- ridge ------------------------------------------------------------------------------------

std::vector<std::string> RidgeTemplate::parameter_names() const {
  return with_pose_names({"height", "half_width"});
}
Eigen::VectorXd RidgeTemplate::parameters() const {
  return pack(params.pose, {params.height, params.half_width});
}
void RidgeTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 8, "ridge");
  params.height = q[6], params.half_width = q[7];
}
Vec3 RidgeTemplate::point(const Sample& s) const {
  return ridge_point<double>(parameters(), patch, s);
}
Vec3 RidgeTemplate::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return with_jacobian<8>(parameters(), [&](const auto& q) {
    return ridge_point<typename std::decay_t<decltype(q)>::Scalar>(q, patch, s);
  }, J);
}
void RidgeTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out, Eigen::MatrixXd& J) const {
  patch_points_with_jacobian<8>(parameters(), patch, samples, [](const auto& q, const auto& frame, const Sample& s) {
    using T = typename std::decay_t<decltype(q)>::Scalar;
    return ridge_point<T>(q, frame, s);
  }, out, J);
}
void RidgeTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out) const {
  const Eigen::VectorXd q = parameters();
  const FrameT<double> frame = frame_t<double>(q, patch);
  out.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) out[i] = ridge_point<double>(q, frame, samples[i]);
}
void RidgeTemplate::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d, Eigen::MatrixXd* J) const {
  distances_with_jacobian<8>(parameters(), pts, [](const auto& l, const auto& q) {
    using T = typename std::decay_t<decltype(l)>::Scalar;
    return ridge_distance<T>(l, q[0], q[1]);
  }, d, J);
}
Layout RidgeTemplate::layout(int n) const {
  check_density(n);
  // Grade across the ridge along the patch axis closer to the ridge's normal direction v: over
  // the patch, the band |y| < w covers an interval of that axis.
  const InPatch at = in_patch(patch, params.pose);
  const double X = patch.length_x / 2, Y = patch.length_y / 2, w = params.half_width;
  const bool along_s = std::abs(at.cos_a) >= std::abs(at.sin_a); // ridge runs mostly along s
  const double c = along_s ? std::abs(at.cos_a) : std::abs(at.sin_a);
  const double slope = along_s ? at.sin_a / at.cos_a : at.cos_a / at.sin_a;
  const double span = (along_s ? X : Y) * std::abs(slope) + w / c;
  const double mid = along_s ? at.t - slope * at.s : at.s - slope * at.t;
  std::vector<double> s = along_s ? uniform_positions(n, -X, X) : graded_positions(n, -X, X, mid, span);
  std::vector<double> t = along_s ? graded_positions(n, -Y, Y, mid, span) : uniform_positions(n, -Y, Y);
  return {grid_layout(s, t), {}};
}

// ---- hole -------------------------------------------------------------------------------------

std::vector<std::string> HoleTemplate::parameter_names() const {
  return with_pose_names({"radius_u", "radius_v", "depth"});
}
Eigen::VectorXd HoleTemplate::parameters() const {
  return pack(params.pose, {params.radius_u, params.radius_v, params.depth});
}
void HoleTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 9, "hole");
  params.radius_u = q[6], params.radius_v = q[7], params.depth = q[8];
}
Vec3 HoleTemplate::point(const Sample& s) const {
  return hole_point<double>(parameters(), patch, s);
}
Vec3 HoleTemplate::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return with_jacobian<9>(parameters(), [&](const auto& q) {
    return hole_point<typename std::decay_t<decltype(q)>::Scalar>(q, patch, s);
  }, J);
}
void HoleTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out, Eigen::MatrixXd& J) const {
  patch_points_with_jacobian<9>(parameters(), patch, samples, [](const auto& q, const auto& frame, const Sample& s) {
    using T = typename std::decay_t<decltype(q)>::Scalar;
    return hole_point<T>(q, frame, s);
  }, out, J);
}
void HoleTemplate::points(const std::vector<Sample>& samples, std::vector<Vec3>& out) const {
  const Eigen::VectorXd q = parameters();
  const FrameT<double> frame = frame_t<double>(q, patch);
  out.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) out[i] = hole_point<double>(q, frame, samples[i]);
}
void HoleTemplate::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d, Eigen::MatrixXd* J) const {
  distances_with_jacobian<9>(parameters(), pts, [](const auto& l, const auto& q) {
    using T = typename std::decay_t<decltype(l)>::Scalar;
    return hole_distance<T>(l, q[0], q[1], q[2]);
  }, d, J);
}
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

// ---- tube -------------------------------------------------------------------------------------

std::vector<std::string> TubeTemplate::parameter_names() const { return with_pose_names({"radius"}); }
Eigen::VectorXd TubeTemplate::parameters() const { return pack(params.pose, {params.radius}); }
void TubeTemplate::set_parameters(const Eigen::VectorXd& q) {
  params.pose = unpack_pose(q, 7, "tube");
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

} // namespace ffit
