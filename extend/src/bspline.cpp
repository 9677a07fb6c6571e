#include "ffit/extend/bspline.h"

#include <algorithm>
#include <cmath>

#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <unsupported/Eigen/Splines>

#include "ffit/kernel/error.h"

namespace ffit {

// One scalar spline per coordinate, all on the same parameters and knots: interpolation is
// linear in the data, so this is the D-dimensional interpolating spline (Eigen's Spline needs a
// compile-time dimension).
struct BSplineCurve::Impl {
  using Spline = Eigen::Spline<double, 1>;
  std::vector<Spline> channels;
  Eigen::VectorXd params;
  int dim = 0;
  int degree = 0;
};

namespace {

// Up to this many points an interpolation is Eigen's own, a dense QR for each coordinate (as it
// always was: the same curves to the last digit); beyond, the same spline by a banded solve.
constexpr Eigen::Index dense_interpolation_limit = 200;

// Chord-length parameters of the columns, scaled to [0, 1].
Eigen::VectorXd chord_parameters(const Eigen::MatrixXd& points) {
  const Eigen::Index n = points.cols();
  if (n < 2) throw InvalidArgument("a B-spline needs at least two points");
  Eigen::VectorXd u(n);
  u[0] = 0;
  for (Eigen::Index i = 1; i < n; ++i) {
    const double step = (points.col(i) - points.col(i - 1)).norm();
    if (!(step > 0)) throw InvalidArgument("a B-spline cannot pass two coincident consecutive points");
    u[i] = u[i - 1] + step;
  }
  return u / u[n - 1];
}

} // namespace

BSplineCurve::BSplineCurve() : impl_(std::make_unique<Impl>()) {}

BSplineCurve BSplineCurve::least_squares(const Eigen::MatrixXd& points, int degree, int spans) {
  using Spline = Impl::Spline;
  if (degree < 1 || spans < 1)
    throw InvalidArgument("a least-squares B-spline needs a degree and a span count of at least 1");
  const Eigen::Index n = points.cols(), controls = degree + spans;
  if (n < controls) throw InvalidArgument("a least-squares B-spline needs at least as many points as control points");
  BSplineCurve curve;
  curve.impl_->params = chord_parameters(points);
  curve.impl_->dim = static_cast<int>(points.rows());
  curve.impl_->degree = degree;
  // clamped uniform knots: degree + 1 zeros, the inner knots, degree + 1 ones
  Spline::KnotVectorType knots(controls + degree + 1);
  for (Eigen::Index i = 0; i < knots.size(); ++i)
    knots[i] = std::clamp(static_cast<double>(i - degree) / spans, 0.0, 1.0);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, controls);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = curve.impl_->params[i];
    const Eigen::Index span = Spline::Span(u, degree, knots);
    const auto basis = Spline::BasisFunctions(u, degree, knots);
    for (Eigen::Index j = 0; j <= degree; ++j) B(i, span - degree + j) = basis[j];
  }
  const Eigen::MatrixXd P = B.colPivHouseholderQr().solve(points.transpose()); // controls x D
  for (int d = 0; d < curve.impl_->dim; ++d)
    curve.impl_->channels.emplace_back(knots, Eigen::MatrixXd(P.col(d).transpose()));
  return curve;
}

BSplineCurve::BSplineCurve(const Eigen::MatrixXd& points, int degree) : impl_(std::make_unique<Impl>()) {
  using Spline = Impl::Spline;
  const Eigen::Index n = points.cols();
  const Eigen::VectorXd u = chord_parameters(points);
  impl_->params = u;
  impl_->dim = static_cast<int>(points.rows());
  impl_->degree = static_cast<int>(std::min<Eigen::Index>(std::max(degree, 1), n - 1));
  if (n <= dense_interpolation_limit) {
    for (int d = 0; d < impl_->dim; ++d)
      impl_->channels.push_back(
          Eigen::SplineFitting<Spline>::Interpolate(Eigen::MatrixXd(points.row(d)), impl_->degree, u));
    return;
  }
  // Eigen's interpolation (its knot averaging, the ends clamped) with its collocation matrix
  // banded, as it is (degree + 1 entries a row): one sparse LU for every coordinate, not a dense
  // QR of n x n for each (cubic in the points, and quadratic in memory)
  const Eigen::Index p = impl_->degree;
  const Spline::KnotVectorType params = u.transpose();
  Spline::KnotVectorType knots;
  Eigen::KnotAveraging(params, p, knots);
  std::vector<Eigen::Triplet<double, Eigen::Index>> entries{{0, 0, 1.0}, {n - 1, n - 1, 1.0}};
  entries.reserve(static_cast<std::size_t>(n * (p + 1)));
  for (Eigen::Index i = 1; i + 1 < n; ++i) {
    const Eigen::Index span = Spline::Span(params[i], p, knots);
    const auto basis = Spline::BasisFunctions(params[i], p, knots);
    for (Eigen::Index j = 0; j <= p; ++j) entries.emplace_back(i, span - p + j, basis[j]);
  }
  Eigen::SparseMatrix<double, Eigen::ColMajor, Eigen::Index> A(n, n);
  A.setFromTriplets(entries.begin(), entries.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double, Eigen::ColMajor, Eigen::Index>> lu(A);
  if (lu.info() != Eigen::Success)
    throw InvalidArgument("a B-spline's interpolation matrix is singular (points repeated along the path?)");
  const Eigen::MatrixXd controls = lu.solve(Eigen::MatrixXd(points.transpose())); // n x D
  for (int d = 0; d < impl_->dim; ++d)
    impl_->channels.emplace_back(knots, Eigen::MatrixXd(controls.col(d).transpose()));
}

BSplineCurve::~BSplineCurve() = default;
BSplineCurve::BSplineCurve(const BSplineCurve& other) : impl_(std::make_unique<Impl>(*other.impl_)) {}
BSplineCurve& BSplineCurve::operator=(const BSplineCurve& other) {
  *impl_ = *other.impl_;
  return *this;
}

int BSplineCurve::dimension() const { return impl_->dim; }
int BSplineCurve::degree() const { return impl_->degree; }
const Eigen::VectorXd& BSplineCurve::parameters() const { return impl_->params; }

Eigen::VectorXd BSplineCurve::derivative(double u) const {
  const double c = std::clamp(u, 0.0, 1.0);
  Eigen::VectorXd d(impl_->dim);
  for (int k = 0; k < impl_->dim; ++k) d[k] = impl_->channels[static_cast<std::size_t>(k)].derivatives(c, 1)(0, 1);
  return d;
}

Eigen::VectorXd BSplineCurve::point(double u) const {
  const double c = std::clamp(u, 0.0, 1.0);
  Eigen::VectorXd p(impl_->dim);
  for (int k = 0; k < impl_->dim; ++k) p[k] = impl_->channels[static_cast<std::size_t>(k)](c)(0);
  if (u != c) p += (u - c) * derivative(c);
  return p;
}

double BSplineCurve::length(double a, double b) const {
  const auto speed = [&](double u) { return derivative(u).norm(); };
  // Composite Simpson over the knot spans, refined until two levels agree.
  auto simpson = [&](int pieces) {
    const double h = (b - a) / pieces;
    double sum = speed(a) + speed(b);
    for (int i = 1; i < pieces; ++i) sum += speed(a + i * h) * (i % 2 ? 4 : 2);
    return sum * h / 3;
  };
  int pieces = 2 * static_cast<int>(std::max<Eigen::Index>(4, impl_->params.size()));
  double previous = simpson(pieces);
  for (int level = 0; level < 8; ++level) {
    pieces *= 2;
    const double current = simpson(pieces);
    if (std::abs(current - previous) <= 1e-10 * std::max(1.0, std::abs(current))) return current;
    previous = current;
  }
  return previous;
}

} // namespace ffit
