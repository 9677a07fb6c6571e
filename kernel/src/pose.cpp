#include "ffit/kernel/pose.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ffit {

Eigen::Matrix3d skew(const Eigen::Vector3d& a) {
  Eigen::Matrix3d K;
  K << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return K;
}

Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& w) {
  const double t2 = w.squaredNorm();
  const Eigen::Matrix3d K = skew(w);
  if (t2 < 1e-16) return Eigen::Matrix3d::Identity() + K + 0.5 * K * K;
  const double t = std::sqrt(t2);
  return Eigen::Matrix3d::Identity() + (std::sin(t) / t) * K + ((1 - std::cos(t)) / t2) * K * K;
}

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  // Eigen's AngleAxis handles the angle-near-pi case through the symmetric part of R.
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& n) {
  const Eigen::Vector3d m = n.normalized();
  const Eigen::Vector3d helper =
      std::abs(m.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  return (helper - helper.dot(m) * m).normalized();
}

Pose Pose::from_axes(const Eigen::Vector3d& center, const Eigen::Vector3d& normal,
                     const Eigen::Vector3d& axis) {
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
