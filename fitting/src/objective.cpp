// One stage of a staged fit: the robust loss of the reverse direction or the paper's forward
// M(T^I, R), the type's own term, as BFGS sees them; and the measures against the flat plane.
#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Eigenvalues>

#include "ffit/kernel/error.h"
#include "staged.h"

namespace ffit::staged {
namespace {

// The vertex-area quadrature weights of a part, one per sample (0 for a sample on no face),
// normalized to sum 1.
std::vector<double> vertex_weights(const FeatureTemplate& t, const PartLayout& part) {
  std::vector<double> w = vertex_areas(part_geometry(t, part));
  const double total = std::accumulate(w.begin(), w.end(), 0.0);
  if (total > 0)
    for (double& x : w) x /= total;
  return w;
}

} // namespace

std::vector<Vec3> subsample(const Region& region, std::size_t count) {
  const double stride = std::max(1.0, static_cast<double>(region.points.size()) / static_cast<double>(count));
  std::vector<Vec3> out;
  for (double i = 0; i < static_cast<double>(region.points.size()); i += stride)
    out.push_back(region.points[static_cast<std::size_t>(i)]);
  return out;
}

StageSetup stage_setup(const Region& region, const FitOptions& o, int stage) {
  const double L = patch_size(region.patch);
  const double noise_scale = o.truncation * region.noise;
  StageSetup s;
  s.lambda =
      o.lambda.empty() ? 0.5 : o.lambda[std::min<std::size_t>(static_cast<std::size_t>(stage), o.lambda.size() - 1)];
  switch (stage) {
    case 0:
      s.density = o.coarse_density, s.points = o.coarse_points, s.scale = std::max(noise_scale, 0.05 * L);
      break;
    case 1:
      s.density = o.fine_density, s.points = std::min(o.fine_stage_points, o.fine_points),
      s.scale = std::max(noise_scale, 0.01 * L);
      break;
    default:
      s.density = o.fine_density, s.points = o.fine_points, s.scale = std::max(noise_scale, 0.002 * L);
      break;
  }
  return s;
}

Geometry part_geometry(const FeatureTemplate& t, const PartLayout& part) {
  std::vector<Vec3> points;
  t.points(part.samples, points);
  Geometry g;
  g.points.reserve(points.size());
  for (const Vec3& p : points) g.points.push_back(to_point(p));
  g.faces = part.faces;
  return g;
}

const Patch& patch_of(const FeatureTemplate& t) {
  if (const Patch* p = t.base_patch()) return *p;
  throw InvalidArgument("a " + t.name() + " has no patch");
}

StageObjective::StageObjective(const Region& region, const FeatureTemplate& start_local, const FitOptions& o, int stage)
    : region_(region), o_(o), setup_(stage_setup(region, o, stage)) {
  R0_ = start_local.pose().matrix();
  o0_ = start_local.pose().center;
  tmpl_ = transformed(start_local, R0_.transpose(), -R0_.transpose() * o0_, 1.0);
  const TemplateKind& kind = tmpl_->kind();
  map_ = kind.parameter_map(*tmpl_, patch_of(start_local));
  for (const Vec3& p : subsample(region, setup_.points)) points_.push_back(R0_.transpose() * (p - o0_));
  if (o.direction == Direction::forward) {
    inner_ = tmpl_->layout(setup_.density).inner;
    // frozen quadrature weights: the vertex areas at the stage's start, normalized
    weights_inner_ = vertex_weights(*tmpl_, inner_);
  }
  StageContext context{region,       o.direction,   setup_.density,
                       setup_.scale, setup_.lambda, [this](const Vec3& p) { return closest_data(p); }};
  term_ = kind.objective_term(context, *tmpl_);
}

double StageObjective::operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
  Eigen::VectorXd dq_dx;
  const Eigen::VectorXd q = map_.to_q(x, &dq_dx);
  tmpl_->set_parameters(q);
  Eigen::VectorXd gq = Eigen::VectorXd::Zero(q.size());
  double f = 0;
  if (o_.direction == Direction::reverse) {
    f = reverse_term(gq);
  } else {
    f = forward_inner_term(gq);
  }
  if (term_) term_->add_to(*tmpl_, q, f, gq);
  grad = gq.cwiseProduct(dq_dx);
  return f;
}

std::unique_ptr<FeatureTemplate> StageObjective::result(const Eigen::VectorXd& x) const {
  auto t = tmpl_->clone();
  t->set_parameters(map_.to_q(x));
  return transformed(*t, R0_, o0_, 1.0);
}

double StageObjective::reverse_term(Eigen::VectorXd& g) {
  Eigen::VectorXd& d = distances_;
  Eigen::MatrixXd& J = jacobian_;
  tmpl_->surface_distances(points_, d, &J);
  const RobustLoss loss{setup_.scale};
  double f = 0;
  Eigen::VectorXd& w = weights_;
  w.resize(d.size());
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    f += loss.value_and_derivative(d[i], w[i]);
  }
  const double n = static_cast<double>(std::max<Eigen::Index>(d.size(), 1));
  g.noalias() = J.transpose() * w / n;
  return f / n;
}

Eigen::MatrixXd StageObjective::gauss_newton_inverse(const Eigen::VectorXd& x) {
  if (o_.direction != Direction::reverse) return {};
  Eigen::VectorXd dq_dx;
  const Eigen::VectorXd q = map_.to_q(x, &dq_dx);
  tmpl_->set_parameters(q);
  Eigen::VectorXd& d = distances_;
  Eigen::MatrixXd& J = jacobian_;
  tmpl_->surface_distances(points_, d, &J);
  const RobustLoss loss{setup_.scale};
  Eigen::VectorXd& w = weights_;
  w.resize(d.size());
  for (Eigen::Index i = 0; i < d.size(); ++i) w[i] = loss.weight(d[i]);
  const Eigen::MatrixXd Jx = J * dq_dx.asDiagonal();
  const Eigen::MatrixXd H =
      Jx.transpose() * w.asDiagonal() * Jx / static_cast<double>(std::max<Eigen::Index>(d.size(), 1));
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(H);
  if (eigen.info() != Eigen::Success || !(eigen.eigenvalues().maxCoeff() > 0)) return {};
  const double floor = 1e-4 * eigen.eigenvalues().maxCoeff();
  const Eigen::VectorXd inverse = eigen.eigenvalues().unaryExpr([floor](double l) { return 1 / std::max(l, floor); });
  return eigen.eigenvectors() * inverse.asDiagonal() * eigen.eigenvectors().transpose();
}

Closest StageObjective::closest_data(const Vec3& p) const {
  Closest c = region_.inlier_tree->closest(R0_ * p + o0_);
  c.point = R0_.transpose() * (c.point - o0_);
  return c;
}

// (the cap is a bound, not a robust scale: the forward direction is the paper's baseline)
double StageObjective::forward_inner_term(Eigen::VectorXd& g) {
  const double cap = 0.1 * patch_size(region_.patch);
  double f = 0;
  tmpl_->points(inner_.samples, sample_points_, sample_jacobians_);
  for (std::size_t i = 0; i < inner_.samples.size(); ++i) {
    const Vec3& p = sample_points_[i];
    const auto J = sample_jacobians_.middleRows<3>(3 * static_cast<Eigen::Index>(i));
    const Closest c = closest_data(p);
    const double w = weights_inner_[i];
    if (c.distance < cap) {
      f += w * c.distance;
      if (c.distance > 0) g += w * J.transpose() * ((p - c.point) / c.distance);
    } else {
      f += w * cap;
    }
  }
  return f;
}

double sigma_cap(const Region& region) { return std::max(10 * region.noise, 0.1 * patch_size(region.patch)); }

double base_plane_sigma(const Region& region) {
  const double cap = sigma_cap(region);
  std::vector<double> plane;
  for (std::size_t i = 0; i < region.points.size(); ++i)
    if (!region.outlier[i])
      plane.push_back(std::min(std::abs((region.points[i] - region.base.center).dot(region.base.normal())), cap));
  return (plane.size() >= 2 ? sigma(plane) : 0.0) * region.scale;
}

} // namespace ffit::staged

namespace ffit {

Objective stage_objective(const Region& region, const FeatureTemplate& start, const FitOptions& options, int stage,
                          Eigen::VectorXd& x0) {
  auto objective = std::make_shared<staged::StageObjective>(region, start, options, stage);
  x0 = objective->x0();
  return [objective](const Eigen::VectorXd& x, Eigen::VectorXd& g) { return (*objective)(x, g); };
}

} // namespace ffit
