/// \file
/// Interpolating B-spline curves through template poses (the paper's B-spline estimator for the
/// next pose of an extendable template, and the path of the swept surface). Built on Eigen's
/// unsupported Splines module.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

namespace ffit {

/// A B-spline curve in R^D through given points at chord-length parameters in [0, 1]: the
/// interpolating spline, or a least-squares (smoothing) one with fewer control points.
class BSplineCurve {
 public:
  /// Interpolates `points` (the columns, at least 2) with degree `min(degree, points - 1)`.
  /// \throw InvalidArgument with fewer than two points or coincident consecutive points.
  BSplineCurve(const Eigen::MatrixXd& points, int degree = 3);
  /// The clamped B-spline of `degree` on `spans` uniform knot spans (degree + spans control
  /// points) nearest the points in least squares. It passes near, not through, noisy points: its
  /// derivatives at the ends are steadier than an interpolant's.
  /// \throw InvalidArgument with fewer points than control points or coincident consecutive points.
  static BSplineCurve least_squares(const Eigen::MatrixXd& points, int degree, int spans);
  ~BSplineCurve();
  /// A copy.
  BSplineCurve(const BSplineCurve&);
  /// Assigns a copy.
  BSplineCurve& operator=(const BSplineCurve&);

  /// The dimension of its points.
  int dimension() const;
  /// Its degree.
  int degree() const;
  /// The parameter of each interpolated point (0 for the first, 1 for the last).
  const Eigen::VectorXd& parameters() const;

  /// The curve at `u`; beyond [0, 1] it continues along the end tangent (linear extrapolation).
  Eigen::VectorXd point(double u) const;
  /// The first derivative with respect to u (constant beyond [0, 1]).
  Eigen::VectorXd derivative(double u) const;
  /// Arc length between parameters a and b (composite Simpson on |derivative|, refined until
  /// two levels agree to 1e-10).
  double length(double a = 0, double b = 1) const;

 private:
  BSplineCurve();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ffit
