// The decision's measure and a fit's uncertainty (TRUST-NOTES.md): every hypothesis scored on
// the same points with the same residual under a contaminated Gaussian, the information
// criterion; the sandwich covariance of the M-estimator; the warnings a person reads first.
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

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

Mixture mixture(const std::vector<double>& r, double u, double noise_start, double noise_floor) {
  Mixture m;
  const double n = static_cast<double>(r.size());
  if (r.empty()) return m;
  double s = std::max(noise_start, noise_floor), e = 0.05;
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
  std::vector<int> out = kind.slides();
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
  const double stride = std::max(1.0, static_cast<double>(inliers) / static_cast<double>(std::max<std::size_t>(count, 1)));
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
Score base_score(const Region& region, const std::vector<Vec3>& points) {
  Vec3 c = region.base.center, n = region.base.normal();
  std::vector<double> r(points.size());
  const double u = stray_density(region), floor = noise_floor(region);
  double s = region.noise;
  Mixture m;
  for (int round = 0; round < 6; ++round) {
    for (std::size_t i = 0; i < points.size(); ++i) r[i] = (points[i] - c).dot(n);
    m = mixture(r, u, s, floor);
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
  return scored(region, mixture(r, u, s, floor), 3, points.size());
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
    pull[i] = g * x;                      // rho'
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
  const std::vector<int> slides = kind.slides();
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
    const ParameterRole role = kind.intrinsics()[static_cast<std::size_t>(k - 6)].role;
    const char* what = role == ParameterRole::extent ? "half the patch's smaller side"
                       : role == ParameterRole::height ? "twice the patch's smaller side"
                                                       : "the patch's smaller side";
    out.push_back({"at_bound", names[static_cast<std::size_t>(k)] + " " + message_number(q[k] * region.scale, 4) + " is at " +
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
      out.push_back({"leaves_region", "the " + name + "'s footprint runs out of the region's data: " + std::to_string(off) + " of " +
                                          std::to_string(border.size()) + " points of its border have no point within " +
                                          message_number(reach * region.scale, 4) +
                                          ", so its size is a lower bound, not a measurement; a larger region would hold it"});
  }
  // noise near the surface's radius of curvature: orthogonal distances are biased there (measured
  // by simulation, tests/test_trust.cpp: at noise 0.9 of a ridge's crest radius two standard
  // errors held the truth in 48% of the seeds, at 0.45 in 93%, at 0.22 in 96%); not where the
  // bend is narrower than the noise (a sharp step's edge: the biased points are a sliver about it)
  const double noise = result.score.noise / region.scale, radius = kind.curvature_radius(local);
  if (noise > 0.25 * radius && noise < kind.bend_width(local))
    out.push_back({"noise_vs_curvature", "the noise (" + message_number(result.score.noise, 4) + ") is " +
                                             message_number(noise / radius, 4) + " of the " + name +
                                             "'s smallest radius of curvature (" + message_number(radius * region.scale, 4) +
                                             "): orthogonal distances are biased there, so its parameters may be off by more than "
                                             "their standard errors"});
  const auto needed = static_cast<std::size_t>(10 * std::max(result.score.parameters, 1));
  if (result.support < needed)
    out.push_back({"low_support", "only " + std::to_string(result.support) + " points lie on the " + name + " for its " +
                                      std::to_string(result.score.parameters) + " free parameters (" + std::to_string(needed) +
                                      " or more hold a fit well): its numbers rest on few points, see standard_errors"});
  return out;
}

} // namespace ffit::staged
