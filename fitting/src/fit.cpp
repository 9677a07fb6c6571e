// Algorithm 1: region preparation, the automatic start, the staged BFGS fit and recognition.
#include "ffit/fitting/fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"

namespace ffit {
namespace {

using Clock = std::chrono::steady_clock;

// Least-squares plane through the selected points: centroid and the normal (smallest eigenvector),
// with the in-plane major axis. Returns the eigenvalues in ascending order through `eig`.
Pose pca_plane(const std::vector<Vec3>& pts, const std::vector<char>& use, Vec3* eig = nullptr) {
  Vec3 c = Vec3::Zero();
  double n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) c += pts[i], n += 1;
  c /= std::max(n, 1.0);
  Mat3 C = Mat3::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) C += (pts[i] - c) * (pts[i] - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C / std::max(n, 1.0));
  if (eig) *eig = es.eigenvalues();
  return Pose::from_axes(c, es.eigenvectors().col(0), es.eigenvectors().col(2));
}

// The bounded positive parameters of each type (index in the parameter vector); they are
// optimized as x with q = bound / (1 + exp(-x)). `frozen` parameters keep their start value.
struct ParameterMap {
  std::vector<std::pair<int, double>> positive; ///< index and upper bound: q = bound / (1 + exp(-x))
  std::vector<std::pair<int, double>> symmetric; ///< index and bound: q = bound tanh(x / bound)
  std::vector<std::pair<int, double>> frozen;   ///< index and the value it keeps

  Eigen::VectorXd to_q(const Eigen::VectorXd& x, Eigen::VectorXd* dq_dx = nullptr) const {
    Eigen::VectorXd q = x;
    if (dq_dx) dq_dx->setOnes(x.size());
    for (const auto& [k, bound] : positive) {
      q[k] = bound / (1 + std::exp(-x[k]));
      if (dq_dx) (*dq_dx)[k] = q[k] * (1 - q[k] / bound);
    }
    for (const auto& [k, bound] : symmetric) {
      const double t = std::tanh(x[k] / bound);
      q[k] = bound * t;
      if (dq_dx) (*dq_dx)[k] = 1 - t * t;
    }
    for (const auto& [k, value] : frozen) {
      q[k] = value;
      if (dq_dx) (*dq_dx)[k] = 0;
    }
    return q;
  }
  Eigen::VectorXd to_x(const Eigen::VectorXd& q) const {
    Eigen::VectorXd x = q;
    for (const auto& [k, bound] : positive) {
      const double f = std::clamp(q[k] / bound, 1e-9, 1 - 1e-9);
      x[k] = std::log(f / (1 - f));
    }
    for (const auto& [k, bound] : symmetric) x[k] = bound * std::atanh(std::clamp(q[k] / bound, -1 + 1e-12, 1 - 1e-12));
    return x;
  }
};

double patch_size(const Patch& p) { return std::min(p.length_x, p.length_y); }

// Radii and widths lie in (0, L/2) (TEMPLATES.md: the footprint lies inside the patch); a
// hole's depth in (0, L), or stays 0 for a hole in a sheet; heights in (-2L, 2L).
ParameterMap parameter_map(const FeatureTemplate& t, const Patch& patch) {
  ParameterMap m;
  const double half = patch_size(patch) / 2;
  switch (t.type()) {
  case TemplateType::bump: m.positive = {{7, half}, {8, half}}, m.symmetric = {{6, 4 * half}}; break;
  case TemplateType::ridge: m.positive = {{7, half}}, m.symmetric = {{6, 4 * half}}; break;
  case TemplateType::hole:
    m.positive = {{6, half}, {7, half}};
    if (t.parameters()[8] > 0) m.positive.emplace_back(8, 2 * half);
    else m.frozen = {{8, 0.0}};
    break;
  case TemplateType::tube: m.positive = {{6, half}}; break;
  }
  return m;
}

const Patch& patch_of(const FeatureTemplate& t) {
  if (const Patch* p = t.base_patch()) return *p;
  throw InvalidArgument("a " + t.name() + " has no patch");
}

// Welsch's bounded robust loss in length units: `c/2 (1 - exp(-d^2 / c^2))`, about d^2 / (2c) for
// |d| << c (least squares, efficient under Gaussian noise), tending to c/2; the pull of a point
// (the derivative) falls off beyond c. (An L1-like loss `c (1 - exp(-|d| / c))` was used before:
// it left noise-dependent biases of up to 2.6% in bump heights and radii on the generated suite
// at 1% noise, against 1.0% for this one.)
struct RobustLoss {
  double c = 1;
  double value(double d) const { return 0.5 * c * (1 - std::exp(-d * d / (c * c))); }
  double derivative(double d) const { return std::exp(-d * d / (c * c)) * d / c; }
};

// A fixed subsample of at most `count` points: every k-th point of the region. Isolated points
// stay in; the robust loss bounds their pull.
std::vector<Vec3> subsample(const Region& region, std::size_t count) {
  const double stride = std::max(1.0, static_cast<double>(region.points.size()) / static_cast<double>(count));
  std::vector<Vec3> out;
  for (double i = 0; i < static_cast<double>(region.points.size()); i += stride)
    out.push_back(region.points[static_cast<std::size_t>(i)]);
  return out;
}

struct StageSetup {
  int density = 5;
  std::size_t points = 1500;
  double scale = 1;
  double lambda = 1;
};

StageSetup stage_setup(const Region& region, const FitOptions& o, int stage) {
  const double L = patch_size(region.patch);
  const double noise_scale = o.truncation * region.noise;
  StageSetup s;
  s.lambda = o.lambda.empty() ? 0.5 : o.lambda[std::min<std::size_t>(static_cast<std::size_t>(stage), o.lambda.size() - 1)];
  switch (stage) {
  case 0: s.density = o.coarse_density, s.points = o.coarse_points, s.scale = std::max(noise_scale, 0.05 * L); break;
  case 1: s.density = o.fine_density, s.points = o.fine_points, s.scale = std::max(noise_scale, 0.01 * L); break;
  default: s.density = o.fine_density, s.points = o.fine_points, s.scale = std::max(noise_scale, 0.002 * L); break;
  }
  return s;
}

constexpr int stage_count = 3;

// The forward direction's correction for the sampling gap at a hole's rim (the reverse one fits the
// rim itself, see refine_rim), in median nearest-neighbour spacings (measured on the
// generated suite: fitted radii exceeded the truth by 0.5 to 1 spacing).
constexpr double hole_gap_spacings = 0.6;

// Beyond this distance from the data a T^O sample counts as fully void; nearer, in proportion.
// (Counting nothing as void within a spacing of the data, where a sampled plate leaves gaps,
// shrank the fitted holes by 10-16%, worse than the +2-6% this way: measured on the suite.)
double void_full(const Region& region) { return 3 * region.noise + 2 * region.spacing; }

// The reverse void term's weight against the loss's scale c (chosen on the generated suite when
// the Welsch loss came in: at 0.25 the worst hole radius was 2.6% off, at 0.5 one hole came out
// 20% too large, at 1 the disk outgrew the hole).
constexpr double void_weight = 0.25;

// A part of a template as a triangle soup: its samples evaluated, the layout's faces (what
// `digitize` would turn into a Surface_mesh, in the same vertex and face order).
Geometry part_geometry(const FeatureTemplate& t, const PartLayout& part) {
  std::vector<Vec3> points;
  t.points(part.samples, points);
  Geometry g;
  g.points.reserve(points.size());
  for (const Vec3& p : points) g.points.push_back(to_point(p));
  g.faces = part.faces;
  return g;
}

// The objective of one stage, in the start frame (the start's pose is the identity there).
class StageObjective {
public:
  StageObjective(const Region& region, const FeatureTemplate& start_local, const FitOptions& o, int stage)
      : region_(region), o_(o), setup_(stage_setup(region, o, stage)) {
    R0_ = start_local.pose().matrix();
    o0_ = start_local.pose().center;
    tmpl_ = transformed(start_local, R0_.transpose(), -R0_.transpose() * o0_, 1.0);
    map_ = parameter_map(*tmpl_, patch_of(start_local));
    for (const Vec3& p : subsample(region, setup_.points)) points_.push_back(R0_.transpose() * (p - o0_));
    layout_ = tmpl_->layout(setup_.density);
    // A hole's T^O needs fewer samples than its T^I: its void term is a mean over a flat disk.
    if (tmpl_->type() == TemplateType::hole) layout_.outer = tmpl_->layout(std::min(setup_.density, 12)).outer;
    // frozen quadrature weights: the vertex areas at the stage's start, normalized
    weights_inner_ = vertex_weights(*tmpl_, layout_.inner);
    weights_outer_ = vertex_weights(*tmpl_, layout_.outer);
    patch_area_ = region.patch.length_x * region.patch.length_y;
    if (tmpl_->type() == TemplateType::hole) start_radius_ = tmpl_->parameters()[6];
  }

  Eigen::VectorXd x0() const { return map_.to_x(tmpl_->parameters()); }
  const StageSetup& setup() const { return setup_; }

  double operator()(const Eigen::VectorXd& x, Eigen::VectorXd& grad) {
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
    if (tmpl_->type() == TemplateType::hole) {
      Eigen::VectorXd gv = Eigen::VectorXd::Zero(q.size());
      const double v = void_term(q, gv, o_.direction == Direction::reverse);
      f -= setup_.lambda * v;
      gq -= setup_.lambda * gv;
      // The void the start found is the hole: a penalty (negligible within one start radius)
      // keeps the disk from wandering to the void beyond the data's edge.
      const double r2 = (q[0] * q[0] + q[1] * q[1]) / (start_radius_ * start_radius_);
      f += 0.1 * setup_.scale * r2 * r2;
      gq[0] += 0.4 * setup_.scale * r2 * q[0] / (start_radius_ * start_radius_);
      gq[1] += 0.4 * setup_.scale * r2 * q[1] / (start_radius_ * start_radius_);
    }
    grad = gq.cwiseProduct(dq_dx);
    return f;
  }

  // The fitted template of this stage, back in the region's local frame.
  std::unique_ptr<FeatureTemplate> result(const Eigen::VectorXd& x) const {
    auto t = tmpl_->clone();
    t->set_parameters(map_.to_q(x));
    return transformed(*t, R0_, o0_, 1.0);
  }

private:
  // The vertex-area quadrature weights of a part, one per sample (0 for a sample on no face),
  // normalized to sum 1.
  static std::vector<double> vertex_weights(const FeatureTemplate& t, const PartLayout& part) {
    std::vector<double> w = vertex_areas(part_geometry(t, part));
    const double total = std::accumulate(w.begin(), w.end(), 0.0);
    if (total > 0)
      for (double& x : w) x /= total;
    return w;
  }

  // Mean robust loss of the points' first-order distances to T^I.
  double reverse_term(Eigen::VectorXd& g) {
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    tmpl_->surface_distances(points_, d, &J);
    const RobustLoss loss{setup_.scale};
    double f = 0;
    Eigen::VectorXd w(d.size());
    for (Eigen::Index i = 0; i < d.size(); ++i) {
      f += loss.value(d[i]);
      w[i] = loss.derivative(d[i]);
    }
    const double n = static_cast<double>(std::max<Eigen::Index>(d.size(), 1));
    g = J.transpose() * w / n;
    return f / n;
  }

  // Closest data point of a template point given in the start frame.
  Closest closest_data(const Vec3& p) const {
    Closest c = region_.inlier_tree->closest(R0_ * p + o0_);
    c.point = R0_.transpose() * (c.point - o0_);
    return c;
  }

  // The paper's M(T^I, R), distances capped at a tenth of the patch (a bound, not a robust scale:
  // the forward direction is the paper's baseline).
  double forward_inner_term(Eigen::VectorXd& g) {
    const double cap = 0.1 * patch_size(region_.patch);
    double f = 0;
    tmpl_->points(layout_.inner.samples, sample_points_, sample_jacobians_);
    for (std::size_t i = 0; i < layout_.inner.samples.size(); ++i) {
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

  // The void term of a hole. Reverse objective:
  // `void_weight * c * area(T^O) / area(patch) * mean v(D)` with `v(D) = min(D / void_full, 1)`,
  // D the distance of a T^O sample to the data: the share of the disk that is void, in the units
  // of the reverse term and bounded by half of what the points the disk displaces could cost
  // there (so the disk cannot buy its way off the data). It grows to first
  // order only while the disk is inside the hole. Forward objective: the paper's M(T^O, R),
  // distances capped at the minor radius b.
  double void_term(const Eigen::VectorXd& q, Eigen::VectorXd& g, bool reverse) {
    const double b = q[7];
    const double tau = reverse ? void_full(region_) : b;
    double m = 0;
    Eigen::VectorXd gm = Eigen::VectorXd::Zero(q.size());
    tmpl_->points(layout_.outer.samples, sample_points_, sample_jacobians_);
    for (std::size_t i = 0; i < layout_.outer.samples.size(); ++i) {
      const Vec3& p = sample_points_[i];
      const auto J = sample_jacobians_.middleRows<3>(3 * static_cast<Eigen::Index>(i));
      const Closest c = closest_data(p);
      const double w = weights_outer_[i];
      if (c.distance <= 0) continue;
      if (c.distance < tau) {
        m += w * c.distance;
        gm += w * J.transpose() * ((p - c.point) / c.distance);
      } else {
        m += w * tau;
        if (!reverse) gm[7] += w; // the cap is b itself
      }
    }
    if (!reverse) {
      g = gm;
      return m;
    }
    const double k = void_weight * setup_.scale * M_PI / (patch_area_ * tau);
    const double area = q[6] * q[7];
    g = k * area * gm;
    g[6] += k * q[7] * m;
    g[7] += k * q[6] * m;
    return k * area * m;
  }

  const Region& region_;
  const FitOptions& o_;
  StageSetup setup_;
  Mat3 R0_;
  Vec3 o0_;
  std::unique_ptr<FeatureTemplate> tmpl_;
  ParameterMap map_;
  std::vector<Vec3> points_;
  Layout layout_;
  std::vector<double> weights_inner_, weights_outer_;
  std::vector<Vec3> sample_points_;   // a part's samples at the current parameters (reused)
  Eigen::MatrixXd sample_jacobians_;  // and their 3 x P Jacobians, stacked
  double patch_area_ = 1;
  double start_radius_ = 1;
};

// ---- a hole's rim: the largest ellipse that the plate's points leave empty -----------------------

// The plate's points are a uniform sample of the plate: the likelihood of a rim is that of no
// point inside it, and grows with the area it frees, so the best rim is the largest ellipse the
// points leave empty (the maximum-likelihood boundary of a uniformly sampled region). Softly, in
// the plane of the fitted hole: `F = -density * area + sum cost(s_i)`, s_i how far point i lies
// inside the ellipse (Sampson's distance), `cost` a softplus of s_i / tau (tau a twentieth of a
// spacing) bounded at `rim_point_cost` points' worth of area, minimized by BFGS over center,
// angle and both radii. The bound lets the rim pass a point that holds back more than that much
// area: an outlier inside the hole not flagged as isolated (unbounded, one such point cost a
// degraded hole 10%); it also lets the rim pass the odd plate point where the sampling is
// sparse, which offsets the empty ellipse's inward bias (measured on the 8,000-point suite when
// chosen: mean radius error +0.6%, worst 2.7%; adding the theoretical gap of
// k / (density * perimeter) for k = 1..5 fitted parameters made the mean worse, +0.7% to +1.3%).
// Only the plate's points count.
constexpr double rim_point_cost = 10;

struct RimResult {
  bool done = false;
  StageReport report;
};

RimResult refine_rim(const Region& region, HoleTemplate& hole) {
  const auto t0 = Clock::now();
  RimResult out;
  const HoleParams start = hole.params;
  const double band = 3 * region.noise + region.spacing;
  const double tau = 0.05 * region.spacing;
  using AD = Eigen::AutoDiffScalar<Eigen::Matrix<double, 5, 1>>;
  HoleParams current = start;
  // Rounds: the plate's points within twice the current ellipse, the ellipse they leave empty;
  // again from there while it moves (a fit that ended a third of the minor radius off the
  // hole's center needed three).
  for (int round = 0; round < 4; ++round) {
    const double a0 = current.radius_u, b0 = current.radius_v;
    std::vector<Eigen::Vector2d> near;
    std::size_t annulus = 0; // points with rho in [1, 1.6]: the plate's density
    for (std::size_t i = 0; i < region.points.size(); ++i) {
      if (region.outlier[i]) continue;
      const Vec3 l = current.pose.to_local(region.points[i]);
      if (std::abs(l.z()) > band) continue;
      const double rho = std::sqrt(std::pow(l.x() / a0, 2) + std::pow(l.y() / b0, 2));
      if (rho >= 1.0 && rho <= 1.6) ++annulus;
      if (rho <= 2.0) near.emplace_back(l.x(), l.y());
    }
    if (annulus < 20) break;
    const double density = static_cast<double>(annulus) / (M_PI * a0 * b0 * (1.6 * 1.6 - 1));
    // x = (center x / b0, center y / b0, angle, log a, log b), relative to the current ellipse's
    // frame; F in units of the points the current ellipse would hold (both for conditioning)
    const double unit = density * M_PI * a0 * b0;
    const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
      const AD cx = AD(x[0], 5, 0) * b0, cy = AD(x[1], 5, 1) * b0, th(x[2], 5, 2), la(x[3], 5, 3), lb(x[4], 5, 4);
      const AD a = exp(la), b = exp(lb), c = cos(th), s = sin(th);
      AD F = -density * M_PI * a * b;
      for (const Eigen::Vector2d& p : near) {
        const AD dx = p.x() - cx, dy = p.y() - cy;
        const AD u = c * dx + s * dy, v = c * dy - s * dx;
        const AD e = (u * u) / (a * a) + (v * v) / (b * b) - 1.0;
        const AD gn = 2.0 * sqrt((u * u) / (a * a * a * a) + (v * v) / (b * b * b * b) + 1e-300);
        const AD inside = -e / gn / tau; // > 0 inside the ellipse, in units of tau
        if (inside.value() < -40) continue; // costs nothing
        // softplus, bounded at rim_point_cost points
        const AD soft = inside.value() > 30 ? AD(inside) : AD(log(1.0 + exp(inside)));
        const AD bounded = rim_point_cost * (1.0 - exp(-soft / rim_point_cost));
        F += bounded;
      }
      g = F.derivatives() / unit;
      return F.value() / unit;
    };
    Eigen::VectorXd x0(5);
    x0 << 0, 0, 0, std::log(a0), std::log(b0);
    BfgsOptions bo;
    bo.max_iterations = 100;
    bo.gradient_tolerance = 1e-9;
    bo.f_tolerance = 1e-12;
    const BfgsResult r = bfgs_minimize(f, x0, bo);
    if (r.status == BfgsStatus::non_finite) break;
    const Vec3 u = current.pose.axis(), v = current.pose.v();
    const double c = std::cos(r.x[2]), s = std::sin(r.x[2]);
    HoleParams next = current;
    next.pose = Pose::from_axes(current.pose.center + b0 * (r.x[0] * u + r.x[1] * v), current.pose.normal(), c * u + s * v);
    next.radius_u = std::exp(r.x[3]), next.radius_v = std::exp(r.x[4]);
    const double moved = b0 * std::hypot(r.x[0], r.x[1]) + std::abs(next.radius_u - a0) + std::abs(next.radius_v - b0);
    current = next;
    out.done = true;
    out.report.points = near.size();
    out.report.objective = r.f * unit;
    out.report.iterations += r.iterations;
    out.report.evaluations += r.evaluations;
    out.report.status = r.status;
    if (moved < 0.1 * region.spacing) break;
  }
  // a rim that wandered off the fit (beyond half its radii) or out of the patch (TEMPLATES.md:
  // radii below L/2) is not a refinement of it
  const Vec3 shift = current.pose.center - start.pose.center;
  const double bound = patch_size(region.patch) / 2;
  if (!out.done || !(std::abs(current.radius_u / start.radius_u - 1) < 0.5 && std::abs(current.radius_v / start.radius_v - 1) < 0.5 &&
                     shift.norm() < 0.6 * start.radius_v && std::max(current.radius_u, current.radius_v) < bound))
    return RimResult{};
  hole.params = current;
  out.report.name = "rim";
  out.report.robust_scale = tau * region.scale;
  out.report.time_s = seconds_since(t0);
  return out;
}

// ---- automatic start ----------------------------------------------------------------------------

struct Moments {
  Vec3 center = Vec3::Zero(); // in the base plane, world-local coordinates
  Vec3 major = Vec3::UnitX();
  double var_major = 0, var_minor = 0;
};

// Weighted centroid and second moments of in-plane positions.
Moments plane_moments(const Region& region, const std::vector<double>& w) {
  const Pose& base = region.base;
  const Vec3 e1 = base.axis(), e2 = base.v();
  double sw = 0;
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] <= 0) continue;
    const Vec3 d = region.points[i] - base.center;
    m += w[i] * Eigen::Vector2d(d.dot(e1), d.dot(e2));
    sw += w[i];
  }
  Moments out;
  if (sw <= 0) {
    out.center = base.center;
    out.major = e1;
    return out;
  }
  m /= sw;
  Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] <= 0) continue;
    const Vec3 d = region.points[i] - base.center;
    const Eigen::Vector2d x = Eigen::Vector2d(d.dot(e1), d.dot(e2)) - m;
    C += w[i] * x * x.transpose();
  }
  C /= sw;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
  out.center = base.center + m.x() * e1 + m.y() * e2;
  out.major = es.eigenvectors()(0, 1) * e1 + es.eigenvectors()(1, 1) * e2;
  // (a single weighted point, or points on a line, can leave a rounding error below 0)
  out.var_major = std::max(es.eigenvalues()(1), 0.0);
  out.var_minor = std::max(es.eigenvalues()(0), 0.0);
  return out;
}

// Heights of the points above the base plane, and the sign of the feature (+1 up, -1 down).
std::vector<double> heights(const Region& region) {
  std::vector<double> z(region.points.size());
  for (std::size_t i = 0; i < z.size(); ++i) z[i] = (region.points[i] - region.base.center).dot(region.base.normal());
  return z;
}

int feature_sign(const Region& region, const std::vector<double>& z) {
  const double t = 3 * region.noise;
  double up = 0, down = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (region.outlier[i]) continue;
    up += std::max(z[i] - t, 0.0);
    down += std::max(-z[i] - t, 0.0);
  }
  return up >= down ? 1 : -1;
}

// Weights for moments: the height above three noise levels of points on the feature's side
// (the excess, so that noise points just over the threshold, all over the patch, weigh little).
std::vector<double> feature_weights(const Region& region, const std::vector<double>& z, int sign) {
  std::vector<double> w(z.size(), 0.0);
  const double t = 3 * region.noise;
  for (std::size_t i = 0; i < z.size(); ++i)
    if (!region.outlier[i] && sign * z[i] > t) w[i] = sign * z[i] - t;
  return w;
}

// The least-squares height for a given footprint and profile: h = sum z phi / sum phi^2, with
// phi the profile at each point's place in the template's frame.
double fit_height(const Pose& pose, const Region& region, const std::vector<double>& z, int sign,
                  double radius_u, double radius_v, bool ridge) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (region.outlier[i]) continue;
    const Vec3 l = pose.to_local(region.points[i]);
    const double phi = ridge ? profile(l.y() / radius_v)
                             : profile(std::sqrt(std::pow(l.x() / radius_u, 2) + std::pow(l.y() / radius_v, 2)));
    num += z[i] * phi;
    den += phi * phi;
  }
  const double h = den > 0 ? num / den : 0.0;
  return std::abs(h) < 3 * region.noise ? sign * 3 * region.noise : h;
}

std::unique_ptr<FeatureTemplate> start_bump_or_ridge(const Region& region, TemplateType type) {
  const std::vector<double> z = heights(region);
  const int sign = feature_sign(region, z);
  // Noise points just above the threshold far from the feature inflate the moments of a low
  // feature (a bump 9 noise levels high started 2.2 times too wide and stalled there): two
  // passes keep only the points within 1.5 times the footprint the moments found.
  const std::vector<double> w0 = feature_weights(region, z, sign);
  Moments m = plane_moments(region, w0);
  for (int pass = 0; pass < 2; ++pass) {
    const double a = std::sqrt(10 * m.var_major), b = std::sqrt(std::max(10 * m.var_minor, 1e-300));
    const Pose frame = Pose::from_axes(m.center, region.base.normal(), m.major);
    std::vector<double> w = w0;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i] <= 0) continue;
      const Vec3 l = frame.to_local(region.points[i]);
      const double rho2 = type == TemplateType::ridge ? std::pow(l.y() / (b * 0.95), 2)
                                                     : std::pow(l.x() / a, 2) + std::pow(l.y() / b, 2);
      if (rho2 > 2.25) w[i] = 0;
    }
    const Moments trimmed = plane_moments(region, w);
    if (trimmed.var_major <= 0) break;
    m = trimmed;
  }
  const double bound = patch_size(region.patch) / 2;
  const double floor = 3 * region.spacing;
  const Pose pose = Pose::from_axes(m.center, region.base.normal(), m.major);
  if (type == TemplateType::bump) {
    BumpParams p;
    p.pose = pose;
    p.radius_u = std::clamp(std::sqrt(10 * m.var_major), floor, 0.9 * bound);
    p.radius_v = std::clamp(std::sqrt(10 * m.var_minor), floor, 0.9 * bound);
    p.height = fit_height(pose, region, z, sign, p.radius_u, p.radius_v, false);
    return std::make_unique<BumpTemplate>(p, region.patch);
  }
  RidgeParams p;
  p.pose = pose;
  p.half_width = std::clamp(std::sqrt(9 * m.var_minor), floor, 0.9 * bound);
  p.height = fit_height(pose, region, z, sign, 0, p.half_width, true);
  return std::make_unique<RidgeTemplate>(p, region.patch);
}

// The hole: the largest empty area of the base plane, away from the patch boundary, on a grid
// of cells a few point spacings wide.
std::unique_ptr<FeatureTemplate> start_hole(const Region& region) {
  const Pose& base = region.base;
  const PatchFrame f = patch_frame(region.patch, base);
  const double X = region.patch.length_x / 2, Y = region.patch.length_y / 2;
  const double cell = std::max(2.5 * region.spacing, 1e-3 * patch_size(region.patch));
  const int nx = std::clamp(static_cast<int>(2 * X / cell), 4, 200), ny = std::clamp(static_cast<int>(2 * Y / cell), 4, 200);
  std::vector<int> count(static_cast<std::size_t>(nx * ny), 0);
  const std::vector<double> z = heights(region);
  const double plate_band = 3 * region.noise + region.spacing; // the plate's points, not its wall's
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i] || std::abs(z[i]) > plate_band) continue;
    const Vec3 d = region.points[i] - f.c;
    const int ix = static_cast<int>((d.dot(f.e1) + X) / (2 * X) * nx), iy = static_cast<int>((d.dot(f.e2) + Y) / (2 * Y) * ny);
    if (ix >= 0 && ix < nx && iy >= 0 && iy < ny) ++count[static_cast<std::size_t>(iy * nx + ix)];
  }
  // A cell is occupied with two points or more: a lone (outlier) point does not close a hole.
  for (int& c : count) c = c >= 2 ? c : 0;
  // The hole's center: the empty cell farthest from any occupied cell whose rays, in 16
  // directions, meet data before the patch border in at least 12 (the void is enclosed, even
  // with a missing sector next to it). Its rim: where 32 rays from it meet data.
  auto occupied = [&](int x, int y) { return count[static_cast<std::size_t>(y * nx + x)] > 0; };
  std::vector<int> dist(count.size(), -1);
  std::vector<int> queue;
  for (int c = 0; c < nx * ny; ++c)
    if (count[static_cast<std::size_t>(c)]) dist[static_cast<std::size_t>(c)] = 0, queue.push_back(c);
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int c = queue[head], cx = c % nx, cy = c / nx;
    const int nb[4][2] = {{cx + 1, cy}, {cx - 1, cy}, {cx, cy + 1}, {cx, cy - 1}};
    for (const auto& n : nb) {
      if (n[0] < 0 || n[1] < 0 || n[0] >= nx || n[1] >= ny) continue;
      const int k = n[1] * nx + n[0];
      if (dist[static_cast<std::size_t>(k)] < 0) dist[static_cast<std::size_t>(k)] = dist[static_cast<std::size_t>(c)] + 1, queue.push_back(k);
    }
  }
  // march from (x, y) along angle a: the distance (in cells) to the first occupied cell, or -1 at the border
  auto ray = [&](double x, double y, double a) {
    for (double t = 0.5;; t += 0.5) {
      const int ix = static_cast<int>(std::floor(x + t * std::cos(a))), iy = static_cast<int>(std::floor(y + t * std::sin(a)));
      if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) return -1.0;
      if (occupied(ix, iy)) return t;
    }
  };
  std::vector<int> order;
  for (int c = 0; c < nx * ny; ++c)
    if (dist[static_cast<std::size_t>(c)] >= 2) order.push_back(c);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return dist[static_cast<std::size_t>(a)] > dist[static_cast<std::size_t>(b)]; });
  int center = -1;
  for (std::size_t i = 0; i < order.size() && center < 0; ++i) {
    const double x = order[i] % nx + 0.5, y = order[i] / nx + 0.5;
    int hits = 0;
    for (int k = 0; k < 16; ++k) hits += ray(x, y, 2 * M_PI * k / 16) > 0;
    if (hits >= 12) center = order[i];
  }
  auto to_patch = [&](double x, double y) { return Eigen::Vector2d(-X + x * 2 * X / nx, -Y + y * 2 * Y / ny); };
  HoleParams p;
  std::vector<Eigen::Vector2d> rim;
  if (center >= 0) {
    // Rays from an off-center point meet the rim unevenly: recast them from the rim points'
    // mean, which moves toward the ellipse's center (three rounds; a start 0.6 minor radii off
    // the center ended in a wrong minimum).
    double x = center % nx + 0.5, y = center / nx + 0.5;
    for (int round = 0; round < 3; ++round) {
      std::vector<Eigen::Vector2d> hits;
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (int k = 0; k < 32; ++k) {
        const double a = 2 * M_PI * k / 32, t = ray(x, y, a);
        if (t > 0) hits.emplace_back(x + t * std::cos(a), y + t * std::sin(a)), mean += hits.back();
      }
      if (hits.size() < 8 && !rim.empty()) break;
      rim.clear();
      for (const auto& h : hits) rim.push_back(to_patch(h.x(), h.y()));
      if (hits.size() < 8) break;
      mean /= static_cast<double>(hits.size());
      const int ix = static_cast<int>(mean.x()), iy = static_cast<int>(mean.y());
      if (ix < 0 || iy < 0 || ix >= nx || iy >= ny || occupied(ix, iy)) break;
      x = mean.x(), y = mean.y();
    }
  }
  if (rim.size() < 8) { // no enclosed void: a small hole at the patch center (the fit will say so)
    p.pose = Pose::from_axes(f.c, base.normal(), f.e1);
    p.radius_u = p.radius_v = std::max(3 * region.spacing, 0.05 * patch_size(region.patch));
  } else {
    // an ellipse through the rim points: center and second moments. Rays evenly spread in angle
    // put E[x^2] = a^2 b / (a + b) and E[y^2] = a b^2 / (a + b) along the axes, so
    // a b = E[x^2] + E[y^2] and a / b = E[x^2] / E[y^2]. (Taking E[x^2] = a^2 / 2, as for
    // points evenly spread along the rim, started a hole of aspect 2.5 at aspect 1.4.)
    Eigen::Vector2d m = Eigen::Vector2d::Zero();
    for (const auto& r : rim) m += r;
    m /= static_cast<double>(rim.size());
    Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
    for (const auto& r : rim) C += (r - m) * (r - m).transpose();
    C /= static_cast<double>(rim.size());
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(C);
    const Vec3 axis = es.eigenvectors()(0, 1) * f.e1 + es.eigenvectors()(1, 1) * f.e2;
    p.pose = Pose::from_axes(f.c + m.x() * f.e1 + m.y() * f.e2, base.normal(), axis);
    const double ex = es.eigenvalues()(1), ey = std::max(es.eigenvalues()(0), 1e-12 * ex + 1e-300);
    p.radius_u = std::sqrt((ex + ey) * ex / ey);
    p.radius_v = std::sqrt((ex + ey) * ey / ex);
  }
  // A wall: points below the plate inside (or at) the footprint.
  std::vector<double> below;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i] || z[i] > -3 * region.noise - region.spacing) continue;
    const Vec3 l = p.pose.to_local(region.points[i]);
    if (std::pow(l.x() / p.radius_u, 2) + std::pow(l.y() / p.radius_v, 2) < 1.5) below.push_back(-z[i]);
  }
  p.depth = below.size() >= 10 ? std::min(quantile(below, 0.95), 1.8 * patch_size(region.patch) / 2) : 0.0;
  const double bound = patch_size(region.patch) / 2;
  p.radius_u = std::min(p.radius_u, 0.9 * bound), p.radius_v = std::min(p.radius_v, 0.9 * bound);
  return std::make_unique<HoleTemplate>(p, region.patch);
}

// Canonical reporting: a >= b, heights >= 0 on bare point sets, a ridge's center over the patch
// center.
void canonical_result(FeatureTemplate& t, const Region& region) {
  auto flip = [](Pose& pose) { // rotate by pi about u: n -> -n
    Mat3 R = pose.matrix();
    R.col(1) = -R.col(1), R.col(2) = -R.col(2);
    pose.rotation = rotation_vector(R);
  };
  const bool oriented = !region.normals.empty();
  if (auto* b = dynamic_cast<BumpTemplate*>(&t)) {
    if (!oriented && b->params.height < 0) b->params.height = -b->params.height, flip(b->params.pose);
    canonicalize(b->params);
  } else if (auto* r = dynamic_cast<RidgeTemplate*>(&t)) {
    if (!oriented && r->params.height < 0) r->params.height = -r->params.height, flip(r->params.pose);
    const PatchFrame f = patch_frame(r->patch, r->params.pose);
    Pose& pose = r->params.pose;
    pose.center += (f.c - pose.center).dot(pose.axis()) * pose.axis();
    Mat3 R = pose.matrix();
    Eigen::Index largest = 0;
    R.col(0).cwiseAbs().maxCoeff(&largest);
    if (R(largest, 0) < 0) R.col(0) = -R.col(0), R.col(1) = -R.col(1), pose.rotation = rotation_vector(R);
  } else if (auto* h = dynamic_cast<HoleTemplate*>(&t)) {
    canonicalize(h->params);
  }
}

// Distances beyond this count as this in sigma (isolated points are left out of sigma).
double sigma_cap(const Region& region) { return std::max(10 * region.noise, 0.1 * patch_size(region.patch)); }

// Whether data surrounds a hole: just outside its rim, in at least 12 of 16 directions, there
// is a point of the region within a few spacings.
bool enclosed(const Region& region, const HoleParams& world) {
  int found = 0;
  for (int k = 0; k < 16; ++k) {
    const double a = 2 * M_PI * k / 16;
    const Vec3 rim = world.pose.to_world(Vec3(1.15 * world.radius_u * std::cos(a), 1.15 * world.radius_v * std::sin(a), 0));
    const double d = region.inlier_tree->distance(region.to_local(rim));
    found += d <= std::max(3 * region.spacing, 0.1 * world.radius_v / region.scale);
  }
  return found >= 12;
}

// Robust sigma of the region's points (isolated ones left out) against its base plane, world units.
double base_plane_sigma(const Region& region) {
  const double cap = sigma_cap(region);
  std::vector<double> plane;
  for (std::size_t i = 0; i < region.points.size(); ++i)
    if (!region.outlier[i]) plane.push_back(std::min(std::abs((region.points[i] - region.base.center).dot(region.base.normal())), cap));
  return (plane.size() >= 2 ? sigma(plane) : 0.0) * region.scale;
}

} // namespace

std::string to_string(Direction d) { return d == Direction::reverse ? "reverse" : "forward"; }

Direction direction_from_string(const std::string& name) {
  if (name == "reverse") return Direction::reverse;
  if (name == "forward") return Direction::forward;
  throw InvalidArgument("unknown objective direction '" + name + "' (expected reverse or forward)");
}

// Points farther than this many median distances from the region's median are detached from it:
// glitches, sentinels, another object; they neither set the frame nor count as the region's.
constexpr double detached_distance = 20;

Region prepare_region(const Geometry& g, const std::string& source) {
  if (g.points.size() < 10) throw InvalidInput(source, "a region needs at least 10 points, got " + std::to_string(g.points.size()));
  Region r;
  // The frame: the centroid and RMS radius of the points near the middle (within
  // `detached_distance` median distances of the median), so that glitches far off neither move
  // nor stretch it; formed in units of the median distance where the data's magnitude could
  // overflow a square.
  const Frame robust = robust_frame(g.points);
  if (!(robust.scale > 0)) throw InvalidInput(source, "all points of the region are identical");
  check_far_points(g.points, robust, source);
  const bool moderate = robust.scale > 1e-100 && robust.scale < 1e100;
  const double unit = moderate ? 1.0 : robust.scale;
  Vec3 c = Vec3::Zero();
  std::size_t near = 0;
  std::vector<char> in_frame(g.points.size());
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    in_frame[i] = safe_distance(to_eigen(g.points[i]), robust.offset) <= detached_distance * robust.scale;
    if (!in_frame[i]) continue;
    c += moderate ? to_eigen(g.points[i]) : robust.to_local(to_eigen(g.points[i]));
    ++near;
  }
  c /= static_cast<double>(near);
  double rms = 0;
  for (std::size_t i = 0; i < g.points.size(); ++i)
    if (in_frame[i]) rms += ((moderate ? to_eigen(g.points[i]) : robust.to_local(to_eigen(g.points[i]))) - c).squaredNorm();
  rms = std::sqrt(rms / static_cast<double>(near)) * unit;
  if (!moderate) c = robust.to_world(c);
  if (!(rms > 0) || !std::isfinite(rms)) throw InvalidInput(source, "all points of the region are identical");
  r.offset = c, r.scale = rms;
  // the region is its attached points: the detached ones are counted, and take no part
  r.points.reserve(near);
  const Frame frame{c, rms};
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if (!in_frame[i]) continue;
    r.points.push_back(frame.to_local(to_eigen(g.points[i])));
    if (g.has_normals()) r.normals.push_back(to_eigen(g.normals[i]));
  }
  r.detached = g.points.size() - near;
  if (r.points.size() < 10)
    throw InvalidInput(source, "the region holds " + std::to_string(r.points.size()) + " points besides the " + std::to_string(r.detached) +
                                   " detached from it; at least 10 are needed");
  r.tree = std::make_shared<PointSetDistance>([&] {
    std::vector<Point> pts;
    for (const Vec3& p : r.points) pts.push_back(to_point(p));
    return pts;
  }());

  // Spacing and isolated points from the k nearest neighbours.
  const std::size_t k = std::min<std::size_t>(10, r.points.size() - 1);
  std::vector<double> kth(r.points.size()), first(r.points.size());
  const std::size_t probe_stride = std::max<std::size_t>(1, r.points.size() / 3000);
  std::vector<double> probe_residual((r.points.size() + probe_stride - 1) / probe_stride, -1.0); // -1: none
  // every point's neighbours, independently: in parallel, results by index, asked in Hilbert
  // order (at 1,000,000 points random order cost the pass half again as much)
  const std::vector<std::size_t> order = hilbert_order(r.points);
  parallel_for(r.points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t at = begin; at < end; ++at) {
      const std::size_t i = order[at];
      const std::vector<std::size_t> nn = r.tree->nearest(r.points[i], k + 1);
      first[i] = nn.size() > 1 ? (r.points[nn[1]] - r.points[i]).norm() : 0;
      kth[i] = (r.points[nn.back()] - r.points[i]).norm();
      if (i % probe_stride == 0 && nn.size() >= 6) {
        // residual of the point from the plane of its neighbours
        Vec3 m = Vec3::Zero();
        for (std::size_t j : nn) m += r.points[j];
        m /= static_cast<double>(nn.size());
        Mat3 C = Mat3::Zero();
        for (std::size_t j : nn) C += (r.points[j] - m) * (r.points[j] - m).transpose();
        const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
        probe_residual[i / probe_stride] = std::abs((r.points[i] - m).dot(es.eigenvectors().col(0)));
      }
    }
  }, 64);
  std::vector<double> residuals;
  for (double x : probe_residual)
    if (x >= 0) residuals.push_back(x);
  r.spacing = median(first);
  const double typical = median(kth);
  r.outlier.assign(r.points.size(), 0);
  std::vector<Point> inliers;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    r.outlier[i] = typical > 0 && kth[i] > 2 * typical; // (typical is 0 where most points are duplicated)
    if (!r.outlier[i]) inliers.push_back(to_point(r.points[i]));
  }
  r.inlier_tree = inliers.size() == r.points.size() ? r.tree : std::make_shared<PointSetDistance>(std::move(inliers));
  // MAD of the residuals, corrected for the point's own weight in its plane (k + 1 points, 3 dof)
  const double kk = static_cast<double>(k + 1);
  r.noise = 1.4826 * median(residuals) * std::sqrt(kk / (kk - 3));

  // Robust base plane: PCA, then refits on the points within 3 MADs of the plane.
  std::vector<char> use(r.points.size());
  for (std::size_t i = 0; i < use.size(); ++i) use[i] = !r.outlier[i];
  Vec3 eig;
  Pose plane = pca_plane(r.points, use, &eig);
  if (!(eig(1) > 1e-12 * eig(2))) throw InvalidInput(source, "the region's points are collinear");
  for (int iteration = 0; iteration < 5; ++iteration) {
    std::vector<double> res;
    for (std::size_t i = 0; i < r.points.size(); ++i)
      if (!r.outlier[i]) res.push_back((r.points[i] - plane.center).dot(plane.normal()));
    const double med = median(res);
    std::vector<double> dev;
    for (double x : res) dev.push_back(std::abs(x - med));
    const double mad = std::max(1.4826 * median(dev), r.noise);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      const double x = (r.points[i] - plane.center).dot(plane.normal());
      use[i] = !r.outlier[i] && std::abs(x - med) <= 3 * mad;
      kept += use[i];
    }
    if (kept < 10) break;
    plane = pca_plane(r.points, use);
  }
  // Orientation: with normals, the side they point to; else PCA's.
  if (!r.normals.empty()) {
    double agree = 0;
    for (std::size_t i = 0; i < r.normals.size(); ++i)
      if (use[i]) agree += r.normals[i].dot(plane.normal());
    if (agree < 0) plane = Pose::from_axes(plane.center, -plane.normal(), plane.axis());
  }
  r.base = plane;

  // The patch: the rectangle of the base plane that holds the points (0.5% and 99.5% quantiles
  // of the in-plane coordinates), turned to the in-plane direction of least area.
  std::vector<Eigen::Vector2d> flat;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    if (r.outlier[i]) continue;
    const Vec3 d = r.points[i] - plane.center;
    flat.emplace_back(d.dot(plane.axis()), d.dot(plane.v()));
  }
  double best_area = std::numeric_limits<double>::infinity(), best_angle = 0;
  for (int step = 0; step < 90; step += 2) {
    const double a = step * M_PI / 180, c = std::cos(a), s = std::sin(a);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& p : flat) {
      const double x = c * p.x() + s * p.y(), y = -s * p.x() + c * p.y();
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    if ((x1 - x0) * (y1 - y0) < best_area) best_area = (x1 - x0) * (y1 - y0), best_angle = a;
  }
  const Vec3 e1 = std::cos(best_angle) * plane.axis() + std::sin(best_angle) * plane.v();
  const Vec3 e2 = plane.normal().cross(e1);
  std::vector<double> xs, ys;
  for (const auto& p : flat) {
    const Vec3 d = p.x() * plane.axis() + p.y() * plane.v();
    xs.push_back(d.dot(e1));
    ys.push_back(d.dot(e2));
  }
  const double x0 = quantile(xs, 0.005), x1 = quantile(xs, 0.995), y0 = quantile(ys, 0.005), y1 = quantile(ys, 0.995);
  r.patch.center = plane.center + 0.5 * (x0 + x1) * e1 + 0.5 * (y0 + y1) * e2;
  r.patch.reference = e1;
  r.patch.length_x = std::max(x1 - x0, 1e-6);
  r.patch.length_y = std::max(y1 - y0, 1e-6);
  r.noise = std::max(r.noise, 1e-6 * patch_size(r.patch));
  return r;
}

std::unique_ptr<FeatureTemplate> start_template(const Region& region, TemplateType type) {
  std::unique_ptr<FeatureTemplate> t;
  switch (type) {
  case TemplateType::bump:
  case TemplateType::ridge: t = start_bump_or_ridge(region, type); break;
  case TemplateType::hole: t = start_hole(region); break;
  case TemplateType::tube: throw InvalidArgument("fit_template fits bump, ridge and hole; tubes are fitted by extend");
  }
  // Where the region gives the moments nothing to go on (no point above the noise), a start in
  // the middle of the patch, a sixth of it wide, three noise levels high: the fit decides.
  Eigen::VectorXd q = t->parameters();
  if (!q.allFinite()) {
    const double width = patch_size(region.patch) / 6;
    q.head<3>() = region.patch.center;
    q.segment<3>(3) = region.base.rotation;
    for (Eigen::Index k = 6; k < q.size(); ++k) q[k] = width;
    if (type != TemplateType::hole) q[6] = 3 * region.noise;
    else q[8] = std::isfinite(q[8]) ? q[8] : 0;
    t->set_parameters(q);
  }
  return t;
}

Objective stage_objective(const Region& region, const FeatureTemplate& start, const FitOptions& options, int stage,
                          Eigen::VectorXd& x0) {
  auto objective = std::make_shared<StageObjective>(region, start, options, stage);
  x0 = objective->x0();
  return [objective](const Eigen::VectorXd& x, Eigen::VectorXd& g) { return (*objective)(x, g); };
}

FitResult fit_template(const Region& region, TemplateType type, const FitOptions& options) {
  const auto t0 = Clock::now();
  FitResult result;
  result.type = type;
  result.direction = options.direction;
  std::unique_ptr<FeatureTemplate> current = start_template(region, type);
  const std::unique_ptr<FeatureTemplate> start_local = current->clone();
  result.start = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  Eigen::MatrixXd H;
  for (int stage = 0; stage < stage_count; ++stage) {
    const auto ts = Clock::now();
    StageObjective objective(region, *current, options, stage);
    BfgsOptions bo;
    bo.max_iterations = options.max_iterations;
    bo.gradient_tolerance = 1e-7;
    bo.f_tolerance = 1e-10;
    bo.inverse_hessian = H;
    const BfgsResult r = bfgs_minimize([&](const Eigen::VectorXd& x, Eigen::VectorXd& g) { return objective(x, g); },
                                       objective.x0(), bo);
    H = r.inverse_hessian;
    std::unique_ptr<FeatureTemplate> next = objective.result(r.x);
    if (!next->parameters().allFinite()) { // kept from the stage before: the objective went off
      result.failure = "the " + current->name() + " fit left the finite numbers";
      result.status = BfgsStatus::non_finite;
      break;
    }
    current = std::move(next);
    StageReport report;
    report.name = stage == 0 ? "coarse" : stage == 1 ? "fine" : "final";
    report.density = objective.setup().density;
    report.points = std::min(objective.setup().points, region.points.size());
    report.robust_scale = objective.setup().scale * region.scale;
    report.lambda = objective.setup().lambda;
    report.objective = r.f;
    report.iterations = r.iterations;
    report.evaluations = r.evaluations;
    report.status = r.status;
    report.time_s = seconds_since(ts);
    result.stages.push_back(report);
    result.iterations += r.iterations;
    result.evaluations += r.evaluations;
    result.objective = r.f;
    result.status = r.status;
  }
  // A stall of the line search at the optimum of a rough objective is a converged fit; only the
  // iteration limit or a non-finite objective is a failure.
  result.converged = result.status == BfgsStatus::converged || result.status == BfgsStatus::line_search_stall;
  bool rim_refined = false;
  if (type == TemplateType::hole && options.direction == Direction::reverse) {
    const RimResult rim = refine_rim(region, static_cast<HoleTemplate&>(*current));
    if (rim.done) {
      rim_refined = true;
      result.stages.push_back(rim.report);
      result.iterations += rim.report.iterations;
      result.evaluations += rim.report.evaluations;
    }
  }
  if (type == TemplateType::hole && !rim_refined) {
    // The sampled plate's nearest points lie beyond the true rim, so the void the fit finds is
    // larger than the hole by about the sampling gap: take it off both radii.
    Eigen::VectorXd q = current->parameters();
    const double gap = hole_gap_spacings * region.spacing;
    q[6] = std::max(q[6] - gap, 0.5 * q[6]), q[7] = std::max(q[7] - gap, 0.5 * q[7]);
    current->set_parameters(q);
  }
  canonical_result(*current, region);

  // Exact measures against the dense T^I (local units, reported in world units), from the
  // samples and faces of the layout (the digitized mesh's soup, without building the mesh).
  Layout dense = current->layout(options.sigma_density);
  Geometry dense_inner = part_geometry(*current, dense.inner);
  if (!has_area(dense_inner)) { // (types.h)
    // the template shrank to nothing (a radius at 0): there is no such feature to measure; the
    // numbers are the start's
    result.failure = "the " + current->name() + " shrank to a surface without area";
    current = start_local->clone();
    dense = current->layout(options.sigma_density);
    dense_inner = part_geometry(*current, dense.inner);
  }
  const MeshDistance to_template(dense_inner);
  const double cap = sigma_cap(region);
  std::vector<double> to_dense(region.points.size());
  parallel_for(region.points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) to_dense[i] = to_template.distance(region.points[i]);
  });
  std::vector<double> capped;
  double reverse_sum = 0;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i]) continue; // an isolated point's distance says nothing of the fit
    reverse_sum += to_dense[i];
    capped.push_back(std::min(to_dense[i], cap));
  }
  result.sigma = (capped.size() >= 2 ? sigma(capped) : 0.0) * region.scale;
  result.robust_cap = cap * region.scale;
  result.mdhd_reverse = reverse_sum / static_cast<double>(std::max<std::size_t>(capped.size(), 1)) * region.scale;
  result.mdhd = mdhd(dense_inner, *region.tree) * region.scale;
  if (type == TemplateType::hole) result.void_distance = mdhd(part_geometry(*current, dense.outer), *region.inlier_tree) * region.scale;
  result.fitted = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  // Whether the feature is there (Algorithm 1's flat null hypothesis): a bump or a ridge explains
  // the points better than the base plane by the margin; a hole's T^O lies in a void the data
  // surrounds, and the hole explains the points about as well as the plane does.
  result.plane_sigma = base_plane_sigma(region);
  const double margin = options.plane_margin;
  if (!result.failure.empty()) {
    result.found = false;
  } else if (type == TemplateType::hole) {
    const auto& h = dynamic_cast<const HoleTemplate&>(*result.fitted).params;
    const bool void_found = result.void_distance >= options.void_fraction * h.radius_v &&
                            h.radius_v >= 5 * region.spacing * region.scale && enclosed(region, h);
    result.found = void_found && result.sigma <= result.plane_sigma / margin;
    if (!result.found)
      result.failure = void_found ? "it explains the points worse than the flat base plane by more than the margin"
                                  : "its T^O lies on the data, not in a void the data surrounds";
  } else {
    result.found = result.sigma < margin * result.plane_sigma;
    if (!result.found) {
      char text[160];
      std::snprintf(text, sizeof text, "its sigma is %.3g times the flat base plane's, where a feature takes less than %.3g times",
                    result.sigma / std::max(result.plane_sigma, 1e-300), margin);
      result.failure = text;
    }
  }
  result.time_s = seconds_since(t0);
  return result;
}

Recognition recognize(const Region& region, const RecognizeOptions& options) {
  const auto t0 = Clock::now();
  Recognition out;
  out.plane_sigma = base_plane_sigma(region);
  FitOptions fit = options.fit;
  fit.plane_margin = options.plane_margin;
  fit.void_fraction = options.void_fraction;
  // the types' fits are independent: side by side (each candidate in its own slot, in order)
  out.candidates.resize(options.types.size());
  parallel_for(options.types.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out.candidates[i] = fit_template(region, options.types[i], fit);
  }, 1);
  // the feature that is there (FitResult::found) with the smallest sigma; none when none is
  out.type = "none";
  double best = std::numeric_limits<double>::infinity();
  for (const FitResult& c : out.candidates)
    if (c.found && c.sigma < best) best = c.sigma, out.type = to_string(c.type);
  out.time_s = seconds_since(t0);
  return out;
}

} // namespace ffit
