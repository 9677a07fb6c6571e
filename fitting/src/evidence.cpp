// The decision's measure and a fit's uncertainty (TRUST-NOTES.md): every hypothesis scored on
// the same points with the same residual under a contaminated Gaussian, the information
// criterion; the sandwich covariance of the M-estimator; the warnings a person reads first.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

#include "ffit/kernel/bfgs.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "staged.h"

namespace ffit::staged {
namespace {

// The residuals' likelihood under `(1 - e) N(r; 0, s^2) + e u`, maximized over s and e by EM.
struct Mixture {
  double log_likelihood = 0;
  double noise = 0;
  double contamination = 0;
};

// The Gaussian part of the mixture's density at residual x: (1 - e) N(x; 0, s^2).
double core(double x, double s, double e) {
  constexpr double root_2pi = 2.5066282746310002;
  return (1 - e) * std::exp(-0.5 * x * x / (s * s)) / (root_2pi * s);
}

// One EM run from (s, e).
Mixture mixture_from(const std::vector<double>& r, double u, double s, double e, double noise_floor) {
  Mixture m;
  const double n = static_cast<double>(r.size());
  if (r.empty()) return m;
  for (int iteration = 0; iteration < 200; ++iteration) {
    double weight = 0, weighted = 0;
    for (double x : r) {
      const double g = core(x, s, e);
      const double w = g / (g + e * u);
      weight += w, weighted += w * x * x;
    }
    const double s_next = std::max(std::sqrt(weighted / std::max(weight, 1e-300)), noise_floor);
    const double e_next = std::clamp(1 - weight / n, 1e-6, 0.5);
    const bool settled = std::abs(s_next - s) <= 1e-9 * s && std::abs(e_next - e) <= 1e-9;
    s = s_next, e = e_next;
    if (settled) break;
  }
  double L = 0;
  for (double x : r) L += std::log(core(x, s, e) + e * u);
  m.log_likelihood = L, m.noise = s, m.contamination = e;
  return m;
}

// EM climbs to the nearest of the likelihood's modes; on exact faces of a CAD mesh there are two
// far apart (a broad noise over every point, or the points on the surface at the noise floor with
// the rest as strays), so it starts twice: from the given noise and from the residuals' MAD, with
// the share beyond three MADs as strays; the better maximum is kept.
Mixture mixture(const std::vector<double>& r, double u, double noise_start, double noise_floor) {
  Mixture best = mixture_from(r, u, std::max(noise_start, noise_floor), 0.05, noise_floor);
  if (r.empty()) return best;
  std::vector<double> a(r.size());
  for (std::size_t i = 0; i < r.size(); ++i) a[i] = std::abs(r[i]);
  const double mad = std::max(1.4826 * median(std::move(a)), noise_floor);
  const double beyond =
      static_cast<double>(std::count_if(r.begin(), r.end(), [&](double x) { return std::abs(x) > 3 * mad; }));
  const double e = std::clamp(beyond / static_cast<double>(r.size()), 1e-6, 0.5);
  const Mixture robust = mixture_from(r, u, mad, e, noise_floor);
  return robust.log_likelihood > best.log_likelihood ? robust : best;
}

// Stray points spread over the region: a uniform density of residuals over the patch's size.
double stray_density(const Region& region) { return 1 / patch_size(region.patch); }

// The floor of the fitted noise: a hundredth of the spacing (on exact data, a mesh's flat faces
// or a template's smooth corner on a sharp one, what lies below it is the surface's own
// discretization, not noise, and a noise fitted below it takes such points for strays), and far
// above the distances' rounding.
double noise_floor(const Region& region) { return std::max(1e-6 * patch_size(region.patch), 0.01 * region.spacing); }

Score scored(const Region& region, const Mixture& m, int parameters, std::size_t n) {
  Score s;
  s.log_likelihood = m.log_likelihood;
  s.parameters = parameters;
  s.points = n;
  s.noise = m.noise * region.scale;
  s.contamination = m.contamination;
  s.bic = -2 * s.log_likelihood + parameters * std::log(static_cast<double>(std::max<std::size_t>(n, 1)));
  return s;
}

// Indices in a template's parameter vector: its kind's frozen ones (from the map), its slides.
std::vector<int> fixed_parameters(const FeatureTemplate& t) {
  const TemplateKind& kind = t.kind();
  std::vector<int> out = base_keeps_slides(t) ? kind.slides() : std::vector<int>{};
  for (const auto& f : kind.parameter_map(t, patch_of(t)).frozen) out.push_back(f.first);
  return out;
}

bool contains(const std::vector<int>& v, int k) { return std::find(v.begin(), v.end(), k) != v.end(); }

// The region's points that are not isolated: those the hypotheses are scored on.
std::size_t inlier_count(const Region& region) {
  return static_cast<std::size_t>(std::count(region.outlier.begin(), region.outlier.end(), 0));
}

} // namespace

std::vector<Vec3> score_points(const Region& region, std::size_t count) {
  const std::size_t inliers = inlier_count(region);
  const double stride =
      std::max(1.0, static_cast<double>(inliers) / static_cast<double>(std::max<std::size_t>(count, 1)));
  std::vector<Vec3> out;
  double next = 0;
  std::size_t k = 0;
  for (std::size_t i = 0; i < region.points.size(); ++i) {
    if (region.outlier[i]) continue;
    if (static_cast<double>(k++) >= next) out.push_back(region.points[i]), next += stride;
  }
  return out;
}

// Reweighted: the residuals' EM weights make the next plane a weighted PCA plane; a few rounds
// from the robust base plane settle it.
BaseFit plane_fit(const Region& region, const std::vector<Vec3>& points) {
  Vec3 c = region.base.center, n = region.base.normal();
  std::vector<double> r(points.size());
  const double u = stray_density(region), floor = noise_floor(region);
  double s = region.noise;
  Mixture m;
  for (int round = 0; round < 6; ++round) {
    for (std::size_t i = 0; i < points.size(); ++i) r[i] = (points[i] - c).dot(n);
    // (after the first round, EM from the last round's maximum: the plane moved little, and the
    // rounds only weigh the points; the score below starts twice again)
    m = round == 0 ? mixture(r, u, s, floor) : mixture_from(r, u, m.noise, m.contamination, floor);
    s = m.noise;
    Vec3 mean = Vec3::Zero();
    double total = 0;
    std::vector<double> w(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      const double g = core(r[i], s, m.contamination);
      w[i] = g / (g + m.contamination * u);
      mean += w[i] * points[i], total += w[i];
    }
    if (!(total > 3)) break;
    mean /= total;
    Mat3 C = Mat3::Zero();
    for (std::size_t i = 0; i < points.size(); ++i) C += w[i] * (points[i] - mean) * (points[i] - mean).transpose();
    const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    c = mean, n = es.eigenvectors().col(0);
  }
  for (std::size_t i = 0; i < points.size(); ++i) r[i] = (points[i] - c).dot(n);
  BaseFit out;
  const Vec3 e1 = region.base.axis() - region.base.axis().dot(n) * n;
  out.pose = Pose::from_axes(c, n, e1.norm() > 1e-9 ? e1 : any_perpendicular(n));
  out.score = scored(region, mixture(r, u, s, floor), 3, points.size());
  return out;
}

// The free entries of a curved base beyond the plane's three: a sphere's curvature, a
// cylinder's curvature and direction, a quadric's two curvatures and direction.
int base_parameters(BaseType type) {
  return type == BaseType::sphere ? 1 : type == BaseType::cylinder ? 2 : type == BaseType::quadric ? 3 : 0;
}

// From the plane: the quadric height field z = a0 + a1 x + a2 y + a3 x^2 + a4 x y + a5 y^2 over
// it by least squares reweighted with the residuals' EM weights (its points off the surface, a
// feature's among them, weigh nothing); `curved_fit` starts from it.
QuadricField quadric_field(const Region& region, const std::vector<Vec3>& points, const BaseFit& plane) {
  QuadricField out;
  out.plane = plane.pose;
  const std::size_t n = points.size();
  if (n < 20) return out;
  const Pose& p0 = plane.pose;
  const double u = stray_density(region), floor = noise_floor(region);
  std::vector<Vec3> l(n);
  for (std::size_t i = 0; i < n; ++i) l[i] = p0.to_local(points[i]);
  Eigen::Matrix<double, 6, 1> a = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<double> r(n);
  double s = std::max(plane.score.noise / region.scale, floor);
  Mixture m;
  for (int round = 0; round < 6; ++round) {
    for (std::size_t i = 0; i < n; ++i) {
      const double x = l[i].x(), y = l[i].y();
      r[i] = l[i].z() - (a[0] + a[1] * x + a[2] * y + a[3] * x * x + a[4] * x * y + a[5] * y * y);
    }
    m = round == 0 ? mixture(r, u, s, floor)
                   : mixture_from(r, u, m.noise, m.contamination, floor); // (as plane_fit's rounds)
    s = m.noise;
    Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      const double g = core(r[i], s, m.contamination), w = g / (g + m.contamination * u);
      const double x = l[i].x(), y = l[i].y();
      Eigen::Matrix<double, 6, 1> f;
      f << 1, x, y, x * x, x * y, y * y;
      A += w * f * f.transpose(), b += w * l[i].z() * f;
    }
    a = A.ldlt().solve(b);
    if (!a.allFinite()) return out;
  }
  out.coefficients = a, out.noise = s, out.valid = true;
  return out;
}

// From the quadric field (the same for every type of base on the same points: computed once), its
// curvatures at the region's middle as the start; then the mean robust loss of the orthogonal
// distances minimized by BFGS over the pose and the base's free entries (on every (n / 2000)-th
// point, rounded down: 2,000 to 4,000 of them where there are more, an M-estimate of three to six
// numbers), and the base scored on all of them.
BaseFit curved_fit(const Region& region, const std::vector<Vec3>& points, BaseType type, const QuadricField& field) {
  BaseFit out;
  out.base.type = type;
  out.score.bic = std::numeric_limits<double>::infinity();
  const std::size_t n = points.size();
  if (!field.valid) return out;
  const Pose& p0 = field.plane;
  const double u = stray_density(region), floor = noise_floor(region);
  const Eigen::Matrix<double, 6, 1>& a = field.coefficients;
  const double s = field.noise;
  // the start: the pose at the middle's foot, tilted by the slopes; the curvatures of the Hessian
  const Vec3 normal = p0.matrix() * Vec3(-a[1], -a[2], 1).normalized();
  Pose pose = Pose::from_axes(p0.to_world(Vec3(0, 0, a[0])), normal, p0.axis());
  Eigen::Matrix2d H;
  H << 2 * a[3], a[4], a[4], 2 * a[5];
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(H);
  const int big = std::abs(es.eigenvalues()[1]) >= std::abs(es.eigenvalues()[0]) ? 1 : 0;
  const Eigen::Vector2d dir = es.eigenvectors().col(big);
  Base start;
  start.type = type;
  start.k1 = type == BaseType::sphere ? es.eigenvalues().mean() : es.eigenvalues()[big];
  start.k2 = type == BaseType::sphere ? start.k1 : type == BaseType::quadric ? es.eigenvalues()[1 - big] : 0.0;
  start.angle = type == BaseType::sphere ? 0.0 : std::atan2(dir.y(), dir.x());
  // BFGS in the start's frame: x = [center, rotation vector, k1, k2, angle], the held entries' gradient 0
  const std::size_t stride = std::max<std::size_t>(1, n / 2000);
  std::vector<Vec3> sub;
  for (std::size_t i = 0; i < n; i += stride) sub.push_back(pose.to_local(points[i]));
  const double c = 3 * s;
  const RobustLoss loss{c};
  const bool hold_k2 = type != BaseType::quadric, hold_angle = type == BaseType::sphere;
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    Base b = start;
    b.k1 = x[6], b.k2 = type == BaseType::sphere ? x[6] : hold_k2 ? 0.0 : x[7], b.angle = hold_angle ? 0.0 : x[8];
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    base_distances(Pose{x.head<3>(), x.segment<3>(3)}, b, sub, d, &J);
    double total = 0;
    Eigen::VectorXd slope(d.size());
    for (Eigen::Index i = 0; i < d.size(); ++i) total += loss.value_and_derivative(d[i], slope[i]);
    g.noalias() = J.transpose() * slope;
    if (hold_k2) g[7] = 0;
    if (hold_angle) g[8] = 0;
    const double m = static_cast<double>(d.size());
    g /= m;
    return total / m;
  };
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(9);
  x0 << 0, 0, 0, 0, 0, 0, start.k1, start.k2, start.angle;
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-8;
  bo.f_tolerance = 1e-12;
  const BfgsResult fit = bfgs_minimize(f, x0, bo);
  if (!fit.x.allFinite()) return out;
  const Mat3 R0 = pose.matrix();
  out.pose = Pose{pose.to_world(fit.x.head<3>()), rotation_vector(R0 * rotation_matrix(fit.x.segment<3>(3)))};
  out.base.k1 = fit.x[6];
  out.base.k2 = type == BaseType::sphere ? fit.x[6] : hold_k2 ? 0.0 : fit.x[7];
  out.base.angle = hold_angle ? 0.0 : fit.x[8];
  // a radius of curvature below the patch is no base of it (its side runs through the patch)
  const double L = patch_size(region.patch);
  if (!(std::max(std::abs(out.base.k1), std::abs(out.base.k2)) * L < 1)) return out;
  Eigen::VectorXd d;
  base_distances(out.pose, out.base, points, d);
  std::vector<double> rd(d.data(), d.data() + d.size());
  out.score = scored(region, mixture(rd, u, s, floor), 3 + base_parameters(type), n);
  return out;
}

Score template_score(const Region& region, const FeatureTemplate& local, const std::vector<Vec3>& points,
                     const std::optional<VoidEvidence>& void_evidence) {
  Eigen::VectorXd d;
  local.surface_distances(points, d, nullptr);
  std::vector<double> r(d.data(), d.data() + d.size());
  const Mixture m = mixture(r, stray_density(region), region.noise, noise_floor(region));
  const int k = static_cast<int>(local.parameters().size() - fixed_parameters(local).size());
  Score s = scored(region, m, k, points.size());
  if (void_evidence) {
    // The points in the void: Poisson with the base's mean there against the template's (its
    // stray share of them, and half a point for a stray point or a rim that bleeds). Counted over
    // the whole region, thinned to the share of its points the residuals were scored on (a
    // Poisson count thinned by f is Poisson with f times its mean), so that the void weighs as
    // much against the residuals on a region of a million points as on one of fifty thousand.
    const double inliers = static_cast<double>(std::max<std::size_t>(inlier_count(region), 1));
    const double f = std::min(1.0, static_cast<double>(points.size()) / inliers);
    const double base = f * void_evidence->density * void_evidence->area;
    const double mine = 0.5 + m.contamination * base;
    if (base > mine) {
      const double k_in = f * static_cast<double>(void_evidence->inside);
      s.void_log_likelihood = k_in * std::log(mine / base) - mine + base;
      s.log_likelihood += s.void_log_likelihood;
      s.bic -= 2 * s.void_log_likelihood;
    }
  }
  return s;
}

// The fit is the final stage's M-estimator of the robust loss rho over the stage's points, so
// C = H^-1 B H^-1 with H = sum rho''(r) J J^T (below, in Huber's form) and B = sum rho'(r)^2 J J^T
// (J the distances' Jacobian), over the parameters the distances determine, in the template's own
// frame (its pose the identity, where a turn about u, v, n is the rotation vector's components).
StandardErrors standard_errors(const Region& region, const FeatureTemplate& local, const FitOptions& options,
                               const std::optional<VoidEvidence>& void_evidence) {
  const Mat3 R0 = local.pose().matrix();
  const Vec3 o0 = local.pose().center;
  const std::unique_ptr<FeatureTemplate> own = transformed(local, R0.transpose(), -R0.transpose() * o0, 1.0);
  const TemplateKind& kind = own->kind();
  std::vector<Vec3> points = subsample(region, options.fine_points);
  for (Vec3& p : points) p = R0.transpose() * (p - o0);
  Eigen::VectorXd d;
  Eigen::MatrixXd J;
  own->surface_distances(points, d, &J);
  const Eigen::Index N = J.cols();
  const double c = stage_setup(region, options, stage_count - 1).scale;
  // rho'' is negative in the loss's tails, and where the fit's scale is small against the noise
  // (the region's noise estimate runs low when the noise exceeds the spacing: 4 times at 3% of the
  // patch) most points are there, and the sum turned H indefinite; so H takes the always positive
  // weights rho'(r) / r, scaled to the same total as rho'' (Huber's form of the sandwich)
  Eigen::VectorXd weight(d.size()), pull(d.size());
  double curvature = 0, weights = 0;
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const double x = d[i] / c, g = std::exp(-x * x);
    curvature += g * (1 - 2 * x * x) / c; // rho'' of RobustLoss
    weight[i] = g / c;                    // rho' / r
    weights += weight[i];
    pull[i] = g * x; // rho'
  }
  weight *= std::max(curvature, 0.0) / std::max(weights, 1e-300);
  std::vector<int> skip = fixed_parameters(*own);
  const std::vector<int> boundary = kind.boundary_parameters();
  skip.insert(skip.end(), boundary.begin(), boundary.end());
  std::vector<int> free;
  for (int k = 0; k < N; ++k)
    if (!contains(skip, k)) free.push_back(k);
  const auto F = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd JF(J.rows(), F);
  for (Eigen::Index j = 0; j < F; ++j) JF.col(j) = J.col(free[static_cast<std::size_t>(j)]);
  const Eigen::MatrixXd H = JF.transpose() * weight.asDiagonal() * JF;
  const Eigen::MatrixXd B = JF.transpose() * pull.cwiseAbs2().asDiagonal() * JF;
  // H^-1 by its eigenvalues: a direction the data does not hold (curvature near 0 or below)
  // gets an error that says so
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  const double top = es.eigenvalues().cwiseAbs().maxCoeff();
  Eigen::VectorXd inverse(F);
  for (Eigen::Index j = 0; j < F; ++j) inverse[j] = 1 / std::max(es.eigenvalues()[j], 1e-12 * top + 1e-300);
  const Eigen::MatrixXd Hinv = es.eigenvectors() * inverse.asDiagonal() * es.eigenvectors().transpose();
  const double n = static_cast<double>(d.size());
  const Eigen::MatrixXd C = Hinv * B * Hinv * (n / std::max(n - static_cast<double>(F), 1.0));
  Eigen::VectorXd variance = Eigen::VectorXd::Zero(N);
  for (Eigen::Index j = 0; j < F; ++j) variance[free[static_cast<std::size_t>(j)]] = std::max(C(j, j), 0.0);
  const VoidEvidence* evidence = void_evidence ? &*void_evidence : nullptr;
  kind.boundary_variances(region, *own, evidence, variance);
  const std::vector<int> slides = base_keeps_slides(*own) ? kind.slides() : std::vector<int>{};
  // An error beyond ten patches (an angle beyond 90 degrees) is one the data does not bound.
  const double inf = std::numeric_limits<double>::infinity(), L = patch_size(region.patch);
  const auto length = [&](double var) { return std::sqrt(var) <= 10 * L ? std::sqrt(var) * region.scale : inf; };
  const auto angle = [&](double var) { return std::sqrt(var) <= M_PI / 2 ? std::sqrt(var) * 180 / M_PI : inf; };
  StandardErrors se;
  double center = 0;
  for (int k = 0; k < 3; ++k)
    if (!contains(slides, k)) center += variance[k];
  se.center = length(center);
  se.normal = angle(variance[3] + variance[4]);
  se.axis = angle(variance[4] + variance[5]);
  se.intrinsic.resize(N - 6);
  for (Eigen::Index k = 6; k < N; ++k) se.intrinsic[k - 6] = length(variance[k]);
  // a curved base's curvatures (1 / length: the world's are the local's over the scale) and its
  // angle (degrees); its held entries 0
  if (own->base.type != BaseType::plane) {
    const Eigen::Index b = N - 3;
    for (Eigen::Index k = b; k < b + 2; ++k)
      se.intrinsic[k - 6] = std::sqrt(variance[k]) <= 10 / L ? std::sqrt(variance[k]) / region.scale : inf;
    se.intrinsic[b + 2 - 6] = angle(variance[b + 2]);
  }
  return se;
}

double bound_share(const FeatureTemplate& t, int k) {
  const ParameterMap map = t.kind().parameter_map(t, patch_of(t));
  const double q = t.parameters()[k];
  for (const auto& entries : {map.positive, map.symmetric})
    for (const auto& [index, bound] : entries)
      if (index == k) return std::abs(q) / bound;
  return 0;
}

} // namespace ffit::staged

namespace ffit {

std::optional<FitWarning> points_left_out(const Region& region) {
  if (region.detached == 0 && region.thinned == 0) return std::nullopt;
  std::string what;
  if (region.detached > 0)
    what = std::to_string(region.detached) + " point" + (region.detached == 1 ? " lies" : "s lie") +
           " far from the region beyond an empty gap as wide as the scan (detached)";
  if (region.thinned > 0)
    what += (what.empty() ? "" : "; ") + std::to_string(region.thinned) +
            " points of a part sampled nine times as densely as the rest or more were thinned to about three times its "
            "density (thinned)";
  return FitWarning{"points_left_out", what + ": they take no part in the fit"};
}

} // namespace ffit

namespace ffit::staged {

std::vector<FitWarning> fit_warnings(const Region& region, const FeatureTemplate& local, const FitResult& result) {
  std::vector<FitWarning> out;
  const TemplateKind& kind = local.kind();
  const std::string name = kind.name();
  if (!result.converged)
    out.push_back({"not_converged", "the " + name + " fit did not converge (" + to_string(result.status) +
                                        "): its numbers are where the optimizer stopped, not an optimum"});
  // a parameter at the end of its map: the region does not hold the end of it
  const ParameterMap map = kind.parameter_map(local, patch_of(local));
  const Eigen::VectorXd q = local.parameters();
  const std::vector<std::string> names = local.parameter_names();
  const auto at_bound = [&](int k, double bound) {
    const double share = std::abs(q[k]) / bound;
    if (!(share >= at_bound_share)) return;
    const std::size_t i = static_cast<std::size_t>(k - 6);
    if (i >= kind.intrinsics().size()) { // a curved base's curvature
      out.push_back(
          {"at_bound", names[static_cast<std::size_t>(k)] + " " + message_number(q[k] / region.scale, 4) + " is at " +
                           message_number(100 * share, 4) +
                           "% of the most its map allows (a radius of curvature of the patch's smaller side, " +
                           message_number(1 / bound * region.scale, 4) +
                           "): the base bends more than a base of this region can"});
      return;
    }
    const ParameterRole role = kind.intrinsics()[i].role;
    const char* what = role == ParameterRole::extent   ? "half the patch's smaller side"
                       : role == ParameterRole::height ? "twice the patch's smaller side"
                                                       : "the patch's smaller side";
    out.push_back(
        {"at_bound", names[static_cast<std::size_t>(k)] + " " + message_number(q[k] * region.scale, 4) + " is at " +
                         message_number(100 * share, 4) + "% of the most its map allows (" +
                         message_number(bound * region.scale, 4) + ", " + what +
                         "): it is a limit of the fit, not a measurement; the region may not hold the whole " + name +
                         ", or not this shape"});
  };
  for (const auto& [k, bound] : map.positive) at_bound(k, bound);
  for (const auto& [k, bound] : map.symmetric) at_bound(k, bound);
  // the footprint's border outside the data
  const std::vector<Vec3> border = kind.footprint_border(local, 32);
  if (!border.empty()) {
    const double reach = 3 * region.spacing + 3 * region.noise;
    int off = 0;
    for (const Vec3& p : border) off += region.inlier_tree->distance(p) > reach;
    if (3 * off > static_cast<int>(border.size()))
      out.push_back(
          {"leaves_region", "the " + name + "'s footprint runs out of the region's data: " + std::to_string(off) +
                                " of " + std::to_string(border.size()) + " points of its border have no point within " +
                                message_number(reach * region.scale, 4) +
                                ", so its size is a lower bound, not a measurement; a larger region would hold it"});
  }
  // noise near the surface's radius of curvature: orthogonal distances are biased there (measured
  // by simulation, tests/test_trust.cpp: at noise 0.9 of a ridge's crest radius two standard
  // errors held the truth in 48% of the seeds, at 0.45 in 93%, at 0.22 in 96%); not where the
  // bend is narrower than the noise (a sharp step's edge: the biased points are a sliver about it)
  const double noise = result.score.noise / region.scale, radius = kind.curvature_radius(local);
  if (noise > 0.25 * radius && noise < kind.bend_width(local))
    out.push_back({"noise_vs_curvature",
                   "the noise (" + message_number(result.score.noise, 4) + ") is " + message_number(noise / radius, 4) +
                       " of the " + name + "'s smallest radius of curvature (" +
                       message_number(radius * region.scale, 4) +
                       "): orthogonal distances are biased there, so its parameters may be off by more than "
                       "their standard errors"});
  // a mesh's region whose points lie off the feature in a large share: on other faces (fit.cpp)
  if (region.surface_faces > 0 && result.score.contamination > max_stray_share)
    out.push_back({"other_surfaces",
                   message_number(100 * result.score.contamination, 3) + "% of the region's points lie off the " +
                       name + ", on other surfaces of the mesh (more than a quarter): the region holds more than the " +
                       name + " and its base; its fit is of the part of the region they explain"});
  if (std::optional<FitWarning> left_out = points_left_out(region)) out.push_back(std::move(*left_out));
  const auto needed = static_cast<std::size_t>(10 * std::max(result.score.parameters, 1));
  if (result.support < needed)
    out.push_back(
        {"low_support", "only " + std::to_string(result.support) + " points lie on the " + name + " for its " +
                            std::to_string(result.score.parameters) + " free parameters (" + std::to_string(needed) +
                            " or more hold a fit well): its numbers rest on few points, see standard_errors"});
  return out;
}

} // namespace ffit::staged
