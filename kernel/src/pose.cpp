#include "ffit/kernel/pose.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>

namespace ffit {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d K;
  K << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return K;
}

namespace {

Eigen::Matrix3d rodrigues(const Eigen::Vector3d& w) {
  const double t2 = w.squaredNorm();
  const Eigen::Matrix3d K = skew(w);
  if (t2 < 1e-16) return Eigen::Matrix3d::Identity() + K + 0.5 * K * K;
  const double t = std::sqrt(t2);
  return Eigen::Matrix3d::Identity() + (std::sin(t) / t) * K + ((1 - std::cos(t)) / t2) * K * K;
}

// The last two rotations asked on this thread, by their vectors' bits: a pose's axes and its
// `to_local` are asked once a point in many loops over a region (a pose's sine and cosine were
// 4% of a whole `ffit recognize`), of one or two poses at a time.
struct RotationMemo {
  Eigen::Vector3d w[2];
  Eigen::Matrix3d R[2];
  bool held[2] = {false, false};
  int next = 0;
};

} // namespace

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& w) {
  thread_local RotationMemo memo;
  for (int k = 0; k < 2; ++k)
    if (memo.held[k] && std::memcmp(memo.w[k].data(), w.data(), 3 * sizeof(double)) == 0) return memo.R[k];
  const int k = memo.next;
  memo.w[k] = w, memo.R[k] = rodrigues(w), memo.held[k] = true, memo.next = 1 - k;
  return memo.R[k];
}

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  // Eigen's AngleAxis handles the angle-near-pi case through the symmetric part of R.
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& n) {
  const Eigen::Vector3d m = n.normalized();
  const Eigen::Vector3d helper = std::abs(m.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (helper - helper.dot(m) * m).normalized();
}

Pose Pose::from_axes(const Eigen::Vector3d& center, const Eigen::Vector3d& normal, const Eigen::Vector3d& axis) {
  const Eigen::Vector3d n = normal.normalized();
  Eigen::Vector3d u = axis - axis.dot(n) * n;
  u = u.norm() > 1e-12 * (axis.norm() + 1) ? u.normalized() : any_perpendicular(n);
  Eigen::Matrix3d R;
  R.col(0) = u;
  R.col(1) = n.cross(u);
  R.col(2) = n;
  return Pose{center, rotation_vector(R)};
}

} // namespace ffit
