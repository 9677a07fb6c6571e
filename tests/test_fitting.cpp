// fitting/: BFGS on functions with known minima; extend/: B-spline interpolation.
#include <catch2/catch.hpp>

#include <cmath>

#include <Eigen/Dense>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/bfgs.h"

using namespace ffit;

namespace {

// (1 - x)^2 + 100 (y - x^2)^2, minimum 0 at (1, 1).
double rosenbrock(const Eigen::VectorXd& x, Eigen::VectorXd& g) {
  const double a = 1 - x[0], b = x[1] - x[0] * x[0];
  g[0] = -2 * a - 400 * x[0] * b;
  g[1] = 200 * b;
  return a * a + 100 * b * b;
}

} // namespace

TEST_CASE("BFGS finds the minimum of the Rosenbrock function", "[fitting][bfgs]") {
  const BfgsResult r = bfgs_minimize(rosenbrock, Eigen::Vector2d(-1.2, 1.0));
  INFO(to_string(r.status) << " after " << r.iterations << " iterations, " << r.evaluations << " evaluations");
  CHECK(r.status == BfgsStatus::converged);
  CHECK((r.x - Eigen::Vector2d(1, 1)).norm() < 1e-6);
  CHECK(r.iterations < 100);
}

TEST_CASE("BFGS minimizes a quadratic in about n iterations", "[fitting][bfgs]") {
  const int n = 6;
  Eigen::MatrixXd M = Eigen::MatrixXd::Random(n, n);
  const Eigen::MatrixXd A = M * M.transpose() + Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1, 2);
  const Eigen::VectorXd solution = A.ldlt().solve(b);
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g = A * x - b;
    return 0.5 * x.dot(A * x) - b.dot(x);
  };
  const BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(n));
  CHECK(r.status == BfgsStatus::converged);
  CHECK((r.x - solution).norm() < 1e-6 * solution.norm());
  CHECK(r.iterations <= 3 * n);
  // the final inverse Hessian approximates A^-1
  CHECK((r.inverse_hessian - A.inverse()).norm() < 0.1 * A.inverse().norm());
}

TEST_CASE("BFGS stops at a kink of the objective without exhausting its line searches", "[fitting][bfgs]") {
  // a bowl with a kink along x0 = 0.3 (|x0 - 0.3| weighs more than the bowl's pull there): the
  // minimum sits on the kink, where no step meets the curvature condition; the line search takes
  // its bracket's low end, a decrease, once what its bracket could still gain is below f_tolerance.
  // Before, each such search ran its 40 evaluations: 183 in all here, to the same minimum.
  const Eigen::Vector3d c(1, -0.5, 2), a(3, 2, 0.5);
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const Eigen::Vector3d d = x - c;
    g = a.cwiseProduct(d);
    g[0] += 3 * (x[0] > 0.3 ? 1.0 : -1.0);
    return 0.5 * d.dot(a.cwiseProduct(d)) + 3 * std::abs(x[0] - 0.3);
  };
  const BfgsResult r = bfgs_minimize(f, Eigen::Vector3d(-1, 1, 0));
  INFO(to_string(r.status) << " after " << r.iterations << " iterations, " << r.evaluations << " evaluations");
  CHECK((r.status == BfgsStatus::converged || r.status == BfgsStatus::line_search_stall));
  CHECK((r.x - Eigen::Vector3d(0.3, -0.5, 2)).norm() < 1e-5);
  CHECK(r.evaluations < 150);
}

TEST_CASE("BFGS reports its termination reason instead of throwing", "[fitting][bfgs]") {
  BfgsOptions few;
  few.max_iterations = 3;
  CHECK(bfgs_minimize(rosenbrock, Eigen::Vector2d(-1.2, 1.0), few).status == BfgsStatus::max_iterations);
  const Objective nan = [](const Eigen::VectorXd&, Eigen::VectorXd& g) {
    g.setConstant(std::nan(""));
    return std::nan("");
  };
  CHECK(bfgs_minimize(nan, Eigen::Vector2d(0, 0)).status == BfgsStatus::non_finite);
  // a function whose "gradient" lies: no descent along -g, the line search stalls
  const Objective liar = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    g = -x - Eigen::VectorXd::Ones(x.size());
    return x.squaredNorm();
  };
  const BfgsResult r = bfgs_minimize(liar, Eigen::Vector2d(1, 1));
  CHECK(r.status == BfgsStatus::line_search_stall);
}

TEST_CASE("a B-spline interpolates its points and measures its length", "[extend][bspline]") {
  const int n = 40;
  Eigen::MatrixXd circle(3, n);
  for (int i = 0; i < n; ++i) {
    const double a = 1.5 * M_PI * i / (n - 1); // three quarters of a circle of radius 2
    circle.col(i) = Eigen::Vector3d(2 * std::cos(a), 2 * std::sin(a), 0.1 * a);
  }
  const BSplineCurve curve(circle);
  CHECK(curve.degree() == 3);
  for (int i = 0; i < n; ++i) CHECK((curve.point(curve.parameters()[i]) - circle.col(i)).norm() < 1e-9);
  const double exact = 1.5 * M_PI * std::sqrt(4 + 0.01);
  CHECK(curve.length() == Approx(exact).epsilon(1e-4));
  // beyond the end it continues along the end tangent
  const Eigen::VectorXd end = curve.point(1), tangent = curve.derivative(1);
  CHECK((curve.point(1.1) - (end + 0.1 * tangent)).norm() < 1e-12);
  // the tangent at the end points along the helix's direction there
  const Eigen::Vector3d helix_tangent(-2 * std::sin(1.5 * M_PI), 2 * std::cos(1.5 * M_PI), 0.1);
  CHECK(tangent.normalized().dot(helix_tangent.normalized()) > 0.999);
  // two points give a line
  Eigen::MatrixXd line(3, 2);
  line << 0, 3, 0, 4, 0, 0;
  const BSplineCurve segment(line);
  CHECK(segment.degree() == 1);
  CHECK(segment.length() == Approx(5));
  Eigen::MatrixXd repeated(3, 2);
  repeated.setZero();
  CHECK_THROWS(BSplineCurve(repeated));
}
