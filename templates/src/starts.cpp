#include "starts.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

namespace ffit::starts {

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

Moments footprint(const Region& region, const std::vector<double>& z, int sign, bool band) {
  const std::vector<double> w0 = feature_weights(region, z, sign);
  Moments m = plane_moments(region, w0);
  for (int pass = 0; pass < 2; ++pass) {
    const double a = std::sqrt(10 * m.var_major), b = std::sqrt(std::max(10 * m.var_minor, 1e-300));
    const Pose frame = Pose::from_axes(m.center, region.base.normal(), m.major);
    std::vector<double> w = w0;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i] <= 0) continue;
      const Vec3 l = frame.to_local(region.points[i]);
      const double rho2 = band ? std::pow(l.y() / (b * 0.95), 2) : std::pow(l.x() / a, 2) + std::pow(l.y() / b, 2);
      if (rho2 > 2.25) w[i] = 0;
    }
    const Moments trimmed = plane_moments(region, w);
    if (trimmed.var_major <= 0) break;
    m = trimmed;
  }
  return m;
}

double fit_height(const Pose& pose, const Region& region, const std::vector<double>& z, int sign,
                  const std::function<double(const Vec3&)>& profile_at) {
  double num = 0, den = 0;
  for (std::size_t i = 0; i < z.size(); ++i) {
    if (region.outlier[i]) continue;
    const double phi = profile_at(pose.to_local(region.points[i]));
    num += z[i] * phi;
    den += phi * phi;
  }
  const double h = den > 0 ? num / den : 0.0;
  return std::abs(h) < 3 * region.noise ? sign * 3 * region.noise : h;
}

} // namespace ffit::starts
