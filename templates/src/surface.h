// The machinery the template types share (internal to templates/): poses and patch frames in
// any scalar type, Eigen's forward-mode AutoDiffScalar for exact derivatives, the first-order
// distance to a height field, the batched Jacobians, the parameter vector's packing and the
// sample layouts. Each type's file (bump.cpp, ...) writes its own surface with these.
#pragma once

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include <unsupported/Eigen/AutoDiff>

#include "ffit/kernel/parallel.h"
#include "ffit/kernel/pose.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/templates.h"

namespace ffit::surface {

template <class T>
using V3 = Eigen::Matrix<T, 3, 1>;
template <class T>
using M3 = Eigen::Matrix<T, 3, 3>;

inline double value_of(double x) { return x; }
template <class D>
double value_of(const Eigen::AutoDiffScalar<D>& x) {
  return x.value();
}

template <class T>
M3<T> skew_t(const V3<T>& a) {
  M3<T> K;
  K << T(0), -a.z(), a.y(), a.z(), T(0), -a.x(), -a.y(), a.x(), T(0);
  return K;
}

// Rodrigues' formula; the truncated series near the identity keeps the derivative finite there.
template <class T>
M3<T> rotation_t(const V3<T>& w) {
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
template <class T>
struct PoseT {
  V3<T> o, u, v, n;
};
template <class T, class Q>
PoseT<T> pose_t(const Q& q) {
  const V3<T> o(q[0], q[1], q[2]);
  const M3<T> R = rotation_t<T>(V3<T>(q[3], q[4], q[5]));
  return {o, R.col(0), R.col(1), R.col(2)};
}

// The base-plane frame of the patch at a pose (see PatchFrame).
template <class T>
struct PatchFrameT {
  V3<T> c, e1, e2;
};
template <class T>
PatchFrameT<T> patch_frame_t(const Patch& patch, const PoseT<T>& p) {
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
template <class T>
T profile_sq(const T& t2) {
  if (value_of(t2) >= 1.0) return T(0);
  const T a = T(1) - t2;
  return a * a * a;
}

// The pose and the patch frame: what every sample of a patch type shares.
template <class T>
struct FrameT {
  PoseT<T> p;
  PatchFrameT<T> f;
};
template <class T, class Q>
FrameT<T> frame_t(const Q& q, const Patch& patch) {
  const PoseT<T> p = pose_t<T>(q);
  return {p, patch_frame_t(patch, p)};
}

// ---- the base a feature sits on (templates.h, Base) ---------------------------------------------

inline bool same_scalar(double a, double b) { return a == b; }
template <class D>
bool same_scalar(const Eigen::AutoDiffScalar<D>& a, const Eigen::AutoDiffScalar<D>& b) {
  return a.value() == b.value() && a.derivatives().size() == b.derivatives().size() &&
         (a.derivatives().array() == b.derivatives().array()).all();
}

// cos and sin of a base's angle. The angle is a parameter, the same for every point of an
// evaluation, so each thread keeps its last answer per scalar type: a curved base's distances
// took a sine and cosine (and their derivatives) three times a point, a tenth of a recognition
// on a cylinder. The same numbers as computing them.
template <class S>
void angle_cos_sin(const S& a, S& c, S& s) {
  using std::cos;
  using std::sin;
  struct Last {
    bool valid = false;
    S a, c, s;
  };
  thread_local Last last;
  if (!last.valid || !same_scalar(a, last.a)) last.a = a, last.c = cos(a), last.s = sin(a), last.valid = true;
  c = last.c, s = last.s;
}

// The base's height z_B at (x, y) of the template's own frame and its slopes, in any scalar type
// (k1, k2, a: the base's parameters). Beyond a cylinder's or sphere's side (k^2 r^2 near 1) the
// root is held at its value there: the patch of a fit lies well inside (|k| L <= 1).
template <class S>
void base_field(BaseType type, const S& k1, const S& k2, const S& a, const S& x, const S& y, S& f, S& fx, S& fy) {
  using std::sqrt;
  const auto root = [](const S& g) { return value_of(g) > 1e-3 ? sqrt(g) : S(std::sqrt(1e-3)); };
  switch (type) {
    case BaseType::plane:
      f = fx = fy = S(0);
      return;
    case BaseType::sphere: {
      const S r2 = x * x + y * y, q = root(S(1) - k1 * k1 * r2);
      f = k1 * r2 / (S(1) + q);
      const S g = k1 / q; // (d f / d r) / r
      fx = g * x, fy = g * y;
      return;
    }
    default:
      break;
  }
  S c, s;
  angle_cos_sin(a, c, s);
  const S xp = c * x + s * y, yp = c * y - s * x;
  if (type == BaseType::cylinder) {
    const S q = root(S(1) - k1 * k1 * xp * xp);
    f = k1 * xp * xp / (S(1) + q);
    const S g = k1 * xp / q; // d f / d x'
    fx = g * c, fy = g * s;
    return;
  }
  f = (k1 * xp * xp + k2 * yp * yp) / S(2);
  fx = k1 * xp * c - k2 * yp * s;
  fy = k1 * xp * s + k2 * yp * c;
}

// The entries a base adds to a template's parameter vector: none for a plane, else k1, k2, a.
inline int base_entries(const Base& b) { return b.type == BaseType::plane ? 0 : 3; }

// `f(std::integral_constant<int, N>)` for a template of N parameters on a plane, N + 3 on a curved
// base: the fixed sizes of the automatic differentiation.
template <int N, class F>
void with_base_size(const Base& b, F f) {
  if (b.type == BaseType::plane)
    f(std::integral_constant<int, N>());
  else
    f(std::integral_constant<int, N + 3>());
}

// A point b (world) of the template's plane lifted onto its base along the normal; the base's
// parameters at q[at], q[at + 1], q[at + 2].
template <class T, class Q>
V3<T> on_base(BaseType type, const Q& q, int at, const PoseT<T>& p, const V3<T>& b) {
  if (type == BaseType::plane) return b;
  const V3<T> d = b - p.o;
  T f, fx, fy;
  base_field<T>(type, T(q[at]), T(q[at + 1]), T(q[at + 2]), d.dot(p.u), d.dot(p.v), f, fx, fy);
  return b + f * p.n;
}

// `t.point(sample, J)` as the batch `t.points({sample}, ...)` computes it (one automatic
// differentiation of the frame and the sample; the same numbers bit for bit).
inline Vec3 batch_point(const FeatureTemplate& t, const Sample& sample, Eigen::Matrix3Xd& J) {
  std::vector<Vec3> out;
  Eigen::MatrixXd JB;
  t.points({sample}, out, JB);
  J = JB;
  return out[0];
}

// A template's pose moved on its base by (sx, sy) in its tangent plane, its axis turned to
// `axis` (projected): the center on the base, the normal the base's there, and `base` (its
// angle) re-expressed in the new frame, so that the base stays where it was (exactly for a
// cylinder or sphere, to the curvatures' change over the shift for a quadric).
Pose move_on_base(const Pose& pose, Base& base, double sx, double sy, const Vec3& axis);

// A height field `field(x, y, f, fx, fy)` with the base's added (its parameters q[at..at + 2]).
template <class T, class Q, class Field>
auto plus_base(BaseType type, const Q& q, int at, Field field) {
  return [type, &q, at, field](const T& x, const T& y, T& f, T& fx, T& fy) {
    field(x, y, f, fx, fy);
    if (type == BaseType::plane) return;
    T b, bx, by;
    base_field<T>(type, T(q[at]), T(q[at + 1]), T(q[at + 2]), x, y, b, bx, by);
    f += b, fx += bx, fy += by;
  };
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
template <class T, class Field>
T height_field_distance(const V3<T>& l, Field field) {
  using std::sqrt;
  T x = l.x(), y = l.y();
  for (int step = 0; step < 2; ++step) {
    T h, hx, hy;
    field(x, y, h, hx, hy);
    const T rz = h - l.z();
    const T g0 = (x - l.x()) + hx * rz, g1 = (y - l.y()) + hy * rz; // J^T r
    const T a = T(1) + hx * hx, b = hx * hy, c = T(1) + hy * hy;    // J^T J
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

// Distances of all points and their N-parameter Jacobian (N = 6 pose + the intrinsics). The
// pose is differentiated once per call: the distance `f(l, q)` sees the point's local
// coordinates `l = R^T (p - o)` and is differentiated by automatic differentiation in l and the
// N - 6 intrinsics only; the chain rule gives the pose columns, `dd/do = -R dd/dl` and
// `dd/dw_j = dd/dl . (dR^T/dw_j (p - o))`. (Differentiating all N through the pose per point
// cost about twice as much.)
// `plain(l, q, value, gl, gq)` (in doubles; gl and gq come zeroed) may answer a point without
// the whole differentiation: where the type knows its distance there in a narrower form (a
// height field flat about the point's foot: flat_height_distance on a plane, base_only_distance
// on a curved base; a hole's plate nearer the point than its wall), it returns true with the
// value and its derivatives in l and in the intrinsics, the numbers `f` gives there bit for bit
// (up to the sign of a zero; with floating-point contraction off, as GCC's ISO C++ mode and
// x86-64's baseline have it: contracted, the two forms may round differently in the last bit);
// else false. (Such points are most of a region's, and each cost the differentiation in 3 + K
// directions, 5 to 7 times the distance on a plane.)
template <int N, class F, class Plain>
void distances_with_jacobian(const Eigen::VectorXd& q0, const std::vector<Vec3>& points, F f, Plain plain,
                             Eigen::VectorXd& d, Eigen::MatrixXd* J) {
  d.resize(static_cast<Eigen::Index>(points.size()));
  const PoseT<double> p = pose_t<double>(q0);
  M3<double> Rt;
  Rt.row(0) = p.u.transpose(), Rt.row(1) = p.v.transpose(), Rt.row(2) = p.n.transpose();
  if (!J) {
    const Eigen::Matrix<double, N - 6, 1> intrinsic = q0.tail<N - 6>();
    parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i)
        d[static_cast<Eigen::Index>(i)] = f(V3<double>(Rt * (points[i] - p.o)), intrinsic);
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
  const Eigen::Matrix<double, K, 1> qd = q0.tail<K>();
  J->resize(static_cast<Eigen::Index>(points.size()), N);
  // one row per point: the points are independent, in parallel
  parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Vec3 x = points[i] - p.o;
      const Vec3 l = Rt * x;
      const Eigen::Index row = static_cast<Eigen::Index>(i);
      Vec3 gl = Vec3::Zero();
      Eigen::Matrix<double, K, 1> gq = Eigen::Matrix<double, K, 1>::Zero();
      double value = 0;
      if (plain(l, qd, value, gl, gq)) {
        d[row] = value;
        J->row(row).tail<K>() = gq.transpose();
      } else {
        const V3<AD> la(AD(l.x(), 3 + K, 0), AD(l.y(), 3 + K, 1), AD(l.z(), 3 + K, 2));
        const AD ad = f(la, q);
        d[row] = ad.value();
        gl = ad.derivatives().template head<3>();
        J->row(row).tail<K>() = ad.derivatives().template tail<K>().transpose();
      }
      J->row(row).head<3>() = -(Rt.transpose() * gl).transpose();
      for (int j = 0; j < 3; ++j) (*J)(row, 3 + j) = gl.dot(dRt[j] * x);
    }
  });
}

// Whether a `plain` callback's intrinsics' derivatives `gq` are those of a template of
// `intrinsics` entries on a curved base (the base's three after them), at compile time: the
// callback is instantiated for both sizes.
template <int intrinsics, class G>
constexpr bool on_curved_base = std::decay_t<G>::SizeAtCompileTime == intrinsics + 3;

// `distances_with_jacobian` without a closed form for any point.
template <int N, class F>
void distances_with_jacobian(const Eigen::VectorXd& q0, const std::vector<Vec3>& points, F f, Eigen::VectorXd& d,
                             Eigen::MatrixXd* J) {
  distances_with_jacobian<N>(
      q0, points, f, [](const Vec3&, const auto&, double&, Vec3&, auto&) { return false; }, d, J);
}

// `height_field_distance` where the field is flat, z = h with zero slopes, about the point's
// vertical projection on a plane (the foot stays there): its value and its derivative in l.z
// (in h it is the negative), the same numbers as the dual numbers give.
inline double flat_height_distance(double lz, double h, double& gz) {
  const double dz = lz - h;
  const double d = std::sqrt(dz * dz + 1e-300);
  gz = (dz + dz) * (0.5 / d);
  if (dz >= 0) return d;
  gz = -gz;
  return -d;
}

// What a feature's height field is at a point: zero, its height q[0] (a step's upper level), both
// with zero slopes, or neither.
enum class Flat { zero, height, no };

// `height_field_distance` of a feature on a curved base (its entries q[at..at + 2]) where the
// feature's field is flat (f = h, fx = fy = 0) at every step of the foot: the base's field alone
// (`plus_base` over that flat field), in 6 dual directions (l, the base's entries; 7 with `gh`, the
// derivative in h, where h is a parameter) instead of 3 + K, each derivative by the same
// operations on the same numbers. The value; the derivatives in l into `gl`, in the base's
// entries into `gb[0..2]`.
template <class Q>
double base_only_distance(BaseType type, const Q& q, int at, const Vec3& l, Vec3& gl, double* gb, double h = 0,
                          double* gh = nullptr) {
  const auto run = [&](auto width) {
    constexpr int W = decltype(width)::value;
    using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, W, 1>>;
    const V3<AD> la(AD(l.x(), W, 0), AD(l.y(), W, 1), AD(l.z(), W, 2));
    const Eigen::Matrix<AD, 3, 1> b(AD(q[at], W, 3), AD(q[at + 1], W, 4), AD(q[at + 2], W, 5));
    const AD level = W == 7 ? AD(h, W, 6) : AD(0);
    const AD d = height_field_distance<AD>(
        la,
        plus_base<AD>(type, b, 0, [&](const AD&, const AD&, AD& f, AD& fx, AD& fy) { f = level, fx = fy = AD(0); }));
    gl = d.derivatives().template head<3>();
    for (int k = 0; k < 3; ++k) gb[k] = d.derivatives()[3 + k];
    if constexpr (W == 7) *gh = d.derivatives()[6];
    return d.value();
  };
  return gh ? run(std::integral_constant<int, 7>()) : run(std::integral_constant<int, 6>());
}

// A `plain` answer on a curved base (the template's `intrinsics` entries, then the base's): where
// the feature's field, `field(x, y, f, fx, fy)` in doubles returning its `Flat`, is zero at every
// step of the foot (its three evaluations), or its height at every one, the base alone
// (base_only_distance); else false. False too in the plane sizes' instantiation.
template <int intrinsics, class Q, class G, class Field>
bool base_alone(BaseType type, const Q& q, const Vec3& l, Field field, double& value, Vec3& gl, G& gq) {
  if constexpr (on_curved_base<intrinsics, G>) {
    int zero = 0, height = 0;
    height_field_distance<double>(
        l, plus_base<double>(type, q, intrinsics, [&](double x, double y, double& f, double& fx, double& fy) {
          const Flat flat = field(x, y, f, fx, fy);
          zero += flat == Flat::zero, height += flat == Flat::height;
        }));
    if (zero == 3)
      value = base_only_distance(type, q, intrinsics, l, gl, gq.data() + intrinsics);
    else if (height == 3)
      value = base_only_distance(type, q, intrinsics, l, gl, gq.data() + intrinsics, q[0], &gq[0]);
    else
      return false;
    return true;
  } else {
    return false;
  }
}

// Evaluates `f(q)` with forward automatic differentiation: the value and the 3 x N Jacobian.
template <int N, class F>
Vec3 with_jacobian(const Eigen::VectorXd& q0, F f, Eigen::Matrix3Xd& J) {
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

std::vector<std::string> with_pose_names(std::initializer_list<const char*> intrinsic, const Base& base);
// The parameter vector: the pose, the intrinsics, the base's entries (base_entries).
Eigen::VectorXd pack(const Pose& pose, std::initializer_list<double> intrinsic, const Base& base);
// The pose of a parameter vector of `expected` entries on a plane (3 more on a curved base, read
// into `base`). \throw InvalidArgument for another size.
Pose unpack_pose(const Eigen::VectorXd& q, int expected, const char* name, Base& base);
void check_density(int n);
std::vector<double> uniform_positions(int n, double lo, double hi);
// n positions over [lo, hi] that put about 60% of the intervals inside [mid - half, mid + half]
// (the feature), the rest spread over the flat surround in proportion to its length. With n = 5:
// lo, mid - half, mid, mid + half, hi.
std::vector<double> graded_positions(int n, double lo, double hi, double mid, double half);
// A grid over (s_i, t_j), vertex (i, j) at index i * nt + j, faces oriented with e1 x e2.
PartLayout grid_layout(const std::vector<double>& s, const std::vector<double>& t);
// The patch coordinates of the feature's center and the angle of its axis in the patch frame.
struct InPatch {
  double s, t, cos_a, sin_a;
};
InPatch in_patch(const Patch& patch, const Pose& pose);
// Rings of `directions.size()` samples (closed around), `rows` rows from row 0 outward; faces
// oriented so that (outward x around) is the part's normal side (reversed with `flip`).
void add_rings(PartLayout& part, int piece, const std::vector<std::pair<double, double>>& directions,
               const std::vector<double>& w, bool center_vertex, bool flip);
// Rotates a pose by pi about its axis u: n -> -n, v -> -v.
void flip_normal(Pose& pose);
// A feature that runs across the patch along its axis (ridge, step): its center slid along the
// axis to the point nearest the patch's center, the axis's sign chosen so that its largest
// component is positive.
// (`slide` false: the center kept, on a base the slide would change, base_keeps_slides)
void center_line_feature(Pose& pose, const Patch& patch, bool slide);
// The layout of a feature that runs across the patch along the pose's axis, in a band of
// half-width `half_width` across it: graded across the band along the patch axis closer to the
// band's direction v (over the patch, the band covers an interval of that axis).
Layout band_layout(int n, const Patch& patch, const Pose& pose, double half_width);
// Points on the two edges of a band of half-width w across its axis (count in all, count / 2 a
// side, from -w to w along the axis about the center): at height z_low on the side y = -w, z_high
// on the side y = w, in the frame of the pose.
// (on the base: the points raised by its height)
std::vector<Vec3> band_border(const Pose& pose, const Base& base, double w, double z_low, double z_high, int count);
// The open cross-section across a feature that runs across its patch: `count` samples from
// -extent w to extent w across its axis, at its center (the patch centred there along the axis).
Section band_section(int count, double extent, double w);

// The vertex-area quadrature weights of a part of a template, one per sample (a third of the
// area of its faces; 0 for a sample on no face), normalized to sum 1.
std::vector<double> part_weights(const FeatureTemplate& t, const PartLayout& part);

// A pose and elliptic radii in canonical form (the type's `canonicalize`): radius_u >= radius_v,
// the in-plane axis u pointing to the positive side of its largest component.
template <class P>
void canonicalize_axes(P& params) {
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

// Each patch type's formulas, which its source specializes before it instantiates PatchTemplate:
//   size: its parameters on a plane, the pose's six and its intrinsics;
//   point<T>(q, frame, sample, base type): the surface point of a sample;
//   distance<T>(l, q, base type): a local point's distance to the surface (q: its intrinsics, then
//     the base's);
//   alone(base type, l, q, value, gl, gq): the distance and its derivatives in closed form where
//     the point has one (beyond the feature at every step of its foot), false elsewhere.
template <class Derived>
struct Shape;

} // namespace ffit::surface

namespace ffit {

template <class D, class P>
Vec3 PatchTemplate<D, P>::point(const Sample& s) const {
  const Eigen::VectorXd q = parameters();
  return surface::Shape<D>::template point<double>(q, surface::frame_t<double>(q, patch), s, base.type);
}

template <class D, class P>
Vec3 PatchTemplate<D, P>::point(const Sample& s, Eigen::Matrix3Xd& J) const {
  return surface::batch_point(*this, s, J);
}

template <class D, class P>
void PatchTemplate<D, P>::points(const std::vector<Sample>& samples, std::vector<Vec3>& out, Eigen::MatrixXd& J) const {
  using Shape = surface::Shape<D>;
  surface::with_base_size<Shape::size>(base, [&](auto n) {
    surface::patch_points_with_jacobian<decltype(n)::value>(
        parameters(), patch, samples,
        [type = base.type](const auto& q, const auto& frame, const Sample& s) {
          using T = typename std::decay_t<decltype(q)>::Scalar;
          return Shape::template point<T>(q, frame, s, type);
        },
        out, J);
  });
}

template <class D, class P>
void PatchTemplate<D, P>::points(const std::vector<Sample>& samples, std::vector<Vec3>& out) const {
  const Eigen::VectorXd q = parameters();
  const surface::FrameT<double> frame = surface::frame_t<double>(q, patch);
  out.resize(samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i)
    out[i] = surface::Shape<D>::template point<double>(q, frame, samples[i], base.type);
}

template <class D, class P>
void PatchTemplate<D, P>::surface_distances(const std::vector<Vec3>& pts, Eigen::VectorXd& d,
                                            Eigen::MatrixXd* J) const {
  using Shape = surface::Shape<D>;
  surface::with_base_size<Shape::size>(base, [&](auto n) {
    surface::distances_with_jacobian<decltype(n)::value>(
        parameters(), pts,
        [type = base.type](const auto& l, const auto& q) {
          using T = typename std::decay_t<decltype(l)>::Scalar;
          return Shape::template distance<T>(l, q, type);
        },
        [type = base.type](const Vec3& l, const auto& q, double& value, Vec3& gl, auto& gq) {
          return Shape::alone(type, l, q, value, gl, gq);
        },
        d, J);
  });
}

} // namespace ffit
