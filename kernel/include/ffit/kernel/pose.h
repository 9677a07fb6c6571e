/// \file
/// Poses and local frames (docs/templates.md, "Pose and local frame"): an origin `o` and a rotation
/// `R` given as a rotation vector (axis times angle, radians). Local axes `u = R e1`, `v = R e2`,
/// `n = R e3`; reported as `center` (o), `normal` (n), `axis` (u). Eigen only, no CGAL.
#pragma once

#include <Eigen/Core>

namespace ffit {

/// Rotation matrix of a rotation vector (Rodrigues' formula; a series near the identity).
Eigen::Matrix3d rotation_matrix(const Eigen::Vector3d& rotation_vector);

/// Rotation vector of a rotation matrix, angle in [0, pi]. \pre `R` is orthonormal, det 1.
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);

/// Skew-symmetric cross-product matrix: `skew(a) * b == a.cross(b)`.
Eigen::Matrix3d skew(const Eigen::Vector3d& a);

/// A template's pose.
struct Pose {
  Eigen::Vector3d center = Eigen::Vector3d::Zero();   ///< o, in the data's units
  Eigen::Vector3d rotation = Eigen::Vector3d::Zero(); ///< rotation vector of R, radians

  /// R, its columns u, v, n.
  Eigen::Matrix3d matrix() const { return rotation_matrix(rotation); }
  Eigen::Vector3d axis() const { return matrix().col(0); }   ///< u
  Eigen::Vector3d v() const { return matrix().col(1); }      ///< v = n x u
  Eigen::Vector3d normal() const { return matrix().col(2); } ///< n

  /// The pose with `center`, normal `normal` and principal direction `axis` (projected into
  /// the plane normal to `normal`; any perpendicular direction if `axis` is parallel to it).
  /// \pre `normal` is not zero.
  static Pose from_axes(const Eigen::Vector3d& center, const Eigen::Vector3d& normal, const Eigen::Vector3d& axis);

  /// World coordinates of local `(x, y, z)`: `o + x u + y v + z n`.
  Eigen::Vector3d to_world(const Eigen::Vector3d& local) const { return center + matrix() * local; }
  /// Local coordinates of a world point.
  Eigen::Vector3d to_local(const Eigen::Vector3d& world) const { return matrix().transpose() * (world - center); }
};

/// A unit vector perpendicular to `n` (deterministic choice). \pre `n` is not zero.
Eigen::Vector3d any_perpendicular(const Eigen::Vector3d& n);

} // namespace ffit
