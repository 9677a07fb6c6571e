// Algorithm 1: region preparation, the automatic start, the staged BFGS fit and recognition. What
// is particular to a template type comes from its kind (ffit/templates/kind.h).
#include "ffit/fitting/fit.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include <Eigen/Eigenvalues>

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

// The objective of one stage, in the start frame (the start's pose is the identity there): the
// distance term of the direction, and the type's own term (a hole's void).
class StageObjective {
public:
  StageObjective(const Region& region, const FeatureTemplate& start_local, const FitOptions& o, int stage)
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
    StageContext context{region, o.direction, setup_.density, setup_.scale, setup_.lambda,
                         [this](const Vec3& p) { return closest_data(p); }};
    term_ = kind.objective_term(context, *tmpl_);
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
    if (term_) term_->add_to(*tmpl_, q, f, gq);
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

  const Region& region_;
  const FitOptions& o_;
  StageSetup setup_;
  Mat3 R0_;
  Vec3 o0_;
  std::unique_ptr<FeatureTemplate> tmpl_;
  ParameterMap map_;
  std::vector<Vec3> points_;
  PartLayout inner_;                  // T^I's layout (the forward direction)
  std::vector<double> weights_inner_;
  std::unique_ptr<ObjectiveTerm> term_;
  std::vector<Vec3> sample_points_;   // a part's samples at the current parameters (reused)
  Eigen::MatrixXd sample_jacobians_;  // and their 3 x P Jacobians, stacked
};

// Distances beyond this count as this in sigma (isolated points are left out of sigma).
double sigma_cap(const Region& region) { return std::max(10 * region.noise, 0.1 * patch_size(region.patch)); }

// Robust sigma of the region's points (isolated ones left out) against its base plane, world units.
double base_plane_sigma(const Region& region) {
  const double cap = sigma_cap(region);
  std::vector<double> plane;
  for (std::size_t i = 0; i < region.points.size(); ++i)
    if (!region.outlier[i]) plane.push_back(std::min(std::abs((region.points[i] - region.base.center).dot(region.base.normal())), cap));
  return (plane.size() >= 2 ? sigma(plane) : 0.0) * region.scale;
}

} // namespace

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
  const auto kd = std::make_shared<PointSetDistance>([&] {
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
      const std::vector<std::size_t> nn = kd->nearest(r.points[i], k + 1);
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
  r.tree = kd;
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
  const TemplateKind& kind = template_kind(type);
  std::unique_ptr<FeatureTemplate> t = kind.start(region);
  // Where the region gives the start nothing to go on (no point above the noise), a start in
  // the middle of the patch, a sixth of it wide, three noise levels high: the fit decides.
  Eigen::VectorXd q = t->parameters();
  if (!q.allFinite()) {
    const double width = patch_size(region.patch) / 6;
    q.head<3>() = region.patch.center;
    q.segment<3>(3) = region.base.rotation;
    const std::vector<ParameterSpec>& specs = kind.intrinsics();
    for (std::size_t i = 0; i < specs.size(); ++i) {
      double& x = q[6 + static_cast<Eigen::Index>(i)];
      switch (specs[i].role) {
      case ParameterRole::extent: x = width; break;
      case ParameterRole::height: x = 3 * region.noise; break;
      case ParameterRole::depth: x = std::isfinite(x) ? x : 0.0; break;
      }
    }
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
  const TemplateKind& kind = current->kind();
  if (const std::optional<Refinement> refined = kind.refine(region, *current, options.direction)) {
    StageReport report;
    report.name = refined->name;
    report.points = refined->points;
    report.robust_scale = refined->robust_scale * region.scale;
    report.objective = refined->objective;
    report.iterations = refined->iterations;
    report.evaluations = refined->evaluations;
    report.status = refined->status;
    report.time_s = refined->time_s;
    result.stages.push_back(report);
    result.iterations += report.iterations;
    result.evaluations += report.evaluations;
  }
  kind.canonicalize(*current, !region.normals.empty());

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
  if (!dense.outer.samples.empty()) result.void_distance = mdhd(part_geometry(*current, dense.outer), *region.inlier_tree) * region.scale;
  result.fitted = transformed(*current, Mat3::Identity(), region.offset, region.scale);
  // Whether the feature is there (Algorithm 1's flat null hypothesis), as its kind decides
  result.plane_sigma = base_plane_sigma(region);
  if (!result.failure.empty()) {
    result.found = false;
  } else {
    Evidence evidence;
    evidence.sigma = result.sigma;
    evidence.plane_sigma = result.plane_sigma;
    evidence.void_distance = result.void_distance;
    evidence.plane_margin = options.plane_margin;
    evidence.void_fraction = options.void_fraction;
    const Verdict verdict = kind.judge(region, *result.fitted, evidence);
    result.found = verdict.found;
    result.failure = verdict.failure;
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
  const std::vector<TemplateType> types = options.types.empty() ? region_types() : options.types;
  // the types' fits are independent: side by side (each candidate in its own slot, in order)
  out.candidates.resize(types.size());
  parallel_for(types.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out.candidates[i] = fit_template(region, types[i], fit);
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
