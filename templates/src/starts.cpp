#include "starts.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include <Eigen/Eigenvalues>

namespace ffit::starts {
namespace {

// The thresholds of the starts' smoothing and footprint (docs/how-it-works.md, "Starts'
// thresholds"; those every type's start keeps to are in starts.h). Each is a property of a
// sampling or of the templates' profile, not of a scan, so none is an option.

// The side of smoothed_heights' cells, in point spacings: about half a point a cell where the
// points are spread at random (the median nearest-neighbour spacing s of a random sampling is
// 0.47 / sqrt(density): a cell of 1.6 s holds 0.6 points), so that a window of kWindowReach cells
// either side, eight spacings wide, holds some fifteen points.
constexpr double kCellSpacings = 1.6;
// The most cells along a side of the smoothing's grid: a region whose points lie far apart along
// one direction gets wider cells rather than a grid of millions.
constexpr int kMaxCells = 1024;
// The cells a smoothing window reaches to either side of a point's own: 5 x 5 cells.
constexpr int kWindowReach = 2;
// The noise of a median of n heights, in noise levels over sqrt(n): a median of n normal values
// has the standard error sqrt(pi / 2) sigma / sqrt(n), 1.2533 sigma / sqrt(n).
constexpr double kMedianNoise = 1.25;
// A smoothed height is off the base beyond this many of its noise levels: a normal value beyond 3
// of them is one in 740, a few points of a region's thousands.
constexpr double kFeatureNoise = 3;
// The side of the cells in which the points off the base are joined into clusters (8-connected),
// in point spacings: a cell of three holds about two points of a random sampling, so a feature's
// points join across the gaps between them, and points six spacings apart are never neighbours.
constexpr double kClusterCellSpacings = 3;
// The passes of the footprint's trim.
constexpr int kTrimPasses = 2;
// Points beyond this squared multiple of the footprint the moments found are left out of its
// next pass: 1.5 times the footprint, squared (the profile's weight is 0 beyond 1; noise points
// far off inflate a low feature's moments).
constexpr double kTrimRadius2 = 2.25;
// A band's half-width over the radius of an ellipse of the same second moment: about
// sqrt(kBandMoment / kEllipseMoment) = 0.949.
constexpr double kBandOfEllipse = 0.95;

// flat_plane's: the planes through triples of points tried for the flat, and their random draw's seed (fixed:
// the start is repeatable). 400 triples draw three points of a plate holding a third of the
// region's points together 15 times on average.
constexpr int kPlateTriples = 400;
constexpr unsigned kPlateSeed = 20261218;
// The points each tried plane is counted on (every k-th beyond).
constexpr std::size_t kPlateCountPoints = 2000;
// A triple spanning less than this share of the patch's area is too near a line for its plane.
constexpr double kPlateMinArea = 1e-4;
// The plate's plane lies within this turn of the base plane's (30 degrees): a wall's, or another
// face's across the region, is steeper.
constexpr double kPlateMaxTurn = M_PI / 6;
// The best plane's refits by its band's principal plane, at most; it has settled once it turns
// by under kPlateSettleTurn (radians) and moves by under kPlateSettleShift of the band.
constexpr int kPlateRefits = 10;
constexpr double kPlateSettleTurn = 1e-4;
constexpr double kPlateSettleShift = 0.1;
// Fewer points than this in a band give no plane: the base plane stands.
constexpr std::size_t kPlateMinPoints = 10;
// The plane replaces the base plane where its band holds kPlateGain times the base plane's points
// and spans kPlateSpan of the patch both ways (on a curved base the best plane is a strip).
constexpr double kPlateGain = 1.5;
constexpr double kPlateSpan = 0.6;

} // namespace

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

Smoothed smoothed_heights(const Region& region, const std::vector<double>& z) {
  const Pose& base = region.base;
  const Vec3 e1 = base.axis(), e2 = base.v();
  std::vector<Eigen::Vector2d> at(z.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (std::size_t i = 0; i < z.size(); ++i) {
    const Vec3 d = region.points[i] - base.center;
    at[i] = Eigen::Vector2d(d.dot(e1), d.dot(e2));
    if (!region.outlier[i]) lo = lo.cwiseMin(at[i]), hi = hi.cwiseMax(at[i]);
  }
  Smoothed out;
  out.z = z;
  out.sd.assign(z.size(), region.noise);
  if (!(hi.x() > lo.x() && hi.y() > lo.y())) return out;
  // cells of 1.6 spacings (about half a point each), at most 1024 a side; windows of 5 x 5
  const double cell =
      std::max({kCellSpacings * region.spacing, (hi.x() - lo.x()) / kMaxCells, (hi.y() - lo.y()) / kMaxCells});
  const int nx = static_cast<int>((hi.x() - lo.x()) / cell) + 1, ny = static_cast<int>((hi.y() - lo.y()) / cell) + 1;
  const auto cell_of = [&](const Eigen::Vector2d& p) {
    const int x = std::clamp(static_cast<int>((p.x() - lo.x()) / cell), 0, nx - 1);
    const int y = std::clamp(static_cast<int>((p.y() - lo.y()) / cell), 0, ny - 1);
    return std::pair<int, int>(x, y);
  };
  // the points' heights sorted by cell (a counting sort): cell c holds values [first[c], first[c + 1])
  std::vector<std::size_t> first(static_cast<std::size_t>(nx * ny) + 1, 0);
  for (std::size_t i = 0; i < z.size(); ++i)
    if (!region.outlier[i]) {
      const auto [x, y] = cell_of(at[i]);
      ++first[static_cast<std::size_t>(y * nx + x) + 1];
    }
  for (std::size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
  std::vector<double> values(first.back());
  std::vector<std::size_t> fill(first.begin(), first.end() - 1);
  for (std::size_t i = 0; i < z.size(); ++i)
    if (!region.outlier[i]) {
      const auto [x, y] = cell_of(at[i]);
      values[fill[static_cast<std::size_t>(y * nx + x)]++] = z[i];
    }
  // the window's median: a stray point near the surface, many noise levels off it, moves a
  // mean (a groove 3 noise levels deep among 5% stray points started as wide as the patch) and
  // not a median; its noise is about 1.25 sigma / sqrt(count)
  // (the points of a cell share its window: its median once, when a point first asks; -1 count: not yet)
  std::vector<double> window, cell_median(static_cast<std::size_t>(nx * ny));
  std::vector<long> cell_count(cell_median.size(), -1);
  for (std::size_t i = 0; i < z.size(); ++i) {
    const auto [x, y] = cell_of(at[i]);
    const std::size_t own = static_cast<std::size_t>(y * nx + x);
    if (cell_count[own] < 0) {
      window.clear();
      // (a window's row of cells is one run of `values`: the cells are sorted row by row)
      const int x0 = std::max(x - kWindowReach, 0), x1 = std::min(x + kWindowReach, nx - 1);
      for (int wy = std::max(y - kWindowReach, 0); wy <= std::min(y + kWindowReach, ny - 1); ++wy) {
        const std::size_t from = first[static_cast<std::size_t>(wy * nx + x0)],
                          to = first[static_cast<std::size_t>(wy * nx + x1) + 1];
        window.insert(window.end(), values.begin() + static_cast<std::ptrdiff_t>(from),
                      values.begin() + static_cast<std::ptrdiff_t>(to));
      }
      cell_count[own] = static_cast<long>(window.size());
      if (!window.empty()) {
        const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
        std::nth_element(window.begin(), mid, window.end());
        cell_median[own] = *mid;
      }
    }
    if (cell_count[own] == 0) continue;
    out.z[i] = cell_median[own];
    out.sd[i] = kMedianNoise * region.noise / std::sqrt(static_cast<double>(cell_count[own]));
  }
  return out;
}

int feature_sign(const Region& region, const Smoothed& s) {
  double up = 0, down = 0;
  for (std::size_t i = 0; i < s.z.size(); ++i) {
    if (region.outlier[i]) continue;
    up += std::max(s.z[i] - kFeatureNoise * s.sd[i], 0.0);
    down += std::max(-s.z[i] - kFeatureNoise * s.sd[i], 0.0);
  }
  return up >= down ? 1 : -1;
}

std::vector<double> feature_weights(const Region& region, const Smoothed& s, int sign) {
  std::vector<double> w(s.z.size(), 0.0);
  for (std::size_t i = 0; i < s.z.size(); ++i)
    if (!region.outlier[i] && sign * s.z[i] > kFeatureNoise * s.sd[i]) w[i] = sign * s.z[i] - kFeatureNoise * s.sd[i];
  return w;
}

// The weights of the heaviest connected cluster of the points off the base (in cells of three
// spacings of the base plane, 8-connected), the others' set to 0: two features in one region give
// the start the heavier one, not the middle between them (two bumps 30 apart gave a start between
// them, from which no bump fitted, and a hole won).
std::vector<double> heaviest_cluster(const Region& region, std::vector<double> w) {
  const Pose& base = region.base;
  const Vec3 e1 = base.axis(), e2 = base.v();
  // (a region whose points mostly share their place, every point twice, has no spacing to tell
  // clusters apart by: one cluster, all of them)
  if (!(region.spacing > 0)) return w;
  const double cell =
      std::max(kClusterCellSpacings * region.spacing, 1e-6 * std::max(region.patch.length_x, region.patch.length_y));
  if (!std::isfinite(cell)) return w;
  const auto cell_of = [&](double x) { return static_cast<long>(std::floor(std::clamp(x / cell, -1e9, 1e9))); };
  std::vector<std::pair<long, long>> at(w.size());
  std::map<std::pair<long, long>, int> label;
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i] <= 0) continue;
    const Vec3 d = region.points[i] - base.center;
    at[i] = {cell_of(d.dot(e1)), cell_of(d.dot(e2))};
    label[at[i]] = -1;
  }
  int next = 0;
  std::vector<double> weight;
  for (auto& [c, l] : label) {
    if (l >= 0) continue;
    std::vector<std::pair<long, long>> stack{c};
    l = next;
    while (!stack.empty()) {
      const auto q = stack.back();
      stack.pop_back();
      for (long dx = -1; dx <= 1; ++dx)
        for (long dy = -1; dy <= 1; ++dy) {
          const auto it = label.find({q.first + dx, q.second + dy});
          if (it != label.end() && it->second < 0) it->second = next, stack.push_back(it->first);
        }
    }
    ++next;
  }
  weight.assign(static_cast<std::size_t>(next), 0.0);
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w[i] > 0) weight[static_cast<std::size_t>(label[at[i]])] += w[i];
  if (next <= 1) return w;
  const int best = static_cast<int>(std::max_element(weight.begin(), weight.end()) - weight.begin());
  for (std::size_t i = 0; i < w.size(); ++i)
    if (w[i] > 0 && label[at[i]] != best) w[i] = 0;
  return w;
}

Moments footprint(const Region& region, const Smoothed& smoothed, int sign, bool band) {
  const std::vector<double> w0 = heaviest_cluster(region, feature_weights(region, smoothed, sign));
  Moments m = plane_moments(region, w0);
  for (int pass = 0; pass < kTrimPasses; ++pass) {
    const double a = std::sqrt(kEllipseMoment * m.var_major),
                 b = std::sqrt(std::max(kEllipseMoment * m.var_minor, 1e-300));
    const Pose frame = Pose::from_axes(m.center, region.base.normal(), m.major);
    std::vector<double> w = w0;
    for (std::size_t i = 0; i < w.size(); ++i) {
      if (w[i] <= 0) continue;
      const Vec3 l = frame.to_local(region.points[i]);
      const double rho2 =
          band ? std::pow(l.y() / (b * kBandOfEllipse), 2) : std::pow(l.x() / a, 2) + std::pow(l.y() / b, 2);
      if (rho2 > kTrimRadius2) w[i] = 0;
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
  return std::abs(h) < kMinHeightNoise * region.noise ? sign * kMinHeightNoise * region.noise : h;
}

// The region's base plane, or the plane that holds the most points near it where that is a flat
// of the region's whole extent (a hole's plate, the flat about a bump or a ridge). A hole's wall can hold more of a
// region's area than its plate (a sphere about a bolt hole in a thick flange: twice as much), and the base plane,
// robust as it is against a minority, then lies across the wall, above the plate (0.027 on
// CGAL's coupling, 5 to 12 degrees off), so that the plate's band held no plate and the start
// found no void. The plate is found by sampling: planes through 400 triples of the points
// (drawn with a fixed seed: the start is repeatable), within 30 degrees of the base plane, each
// counted on at most 2,000 of the points within the plate's band; the best refitted by its
// band's principal plane until it settles. (Seeking the densest heights along the base plane's
// normal instead stayed at the tilt it started from where the region held two levels of a
// part.) It replaces the base plane where its band holds half as many points again as the base
// plane's own, and spans at least 60% of the patch both ways (on a curved base the best plane
// is a strip along the apex).
Pose flat_plane(const Region& region, double band) {
  const double X = region.patch.length_x, Y = region.patch.length_y;
  std::vector<std::size_t> use;
  for (std::size_t i = 0; i < region.points.size(); ++i)
    if (!region.outlier[i]) use.push_back(i);
  if (use.size() < kPlateMinPoints) return region.base;
  auto within = [&](const Pose& p) {
    std::vector<std::size_t> out;
    for (std::size_t i : use)
      if (std::abs((region.points[i] - p.center).dot(p.normal())) <= band) out.push_back(i);
    return out;
  };
  const std::size_t own = within(region.base).size();
  std::mt19937 random(kPlateSeed);
  std::uniform_int_distribution<std::size_t> pick(0, use.size() - 1);
  const std::size_t stride = std::max<std::size_t>(1, use.size() / kPlateCountPoints);
  const double min_area = kPlateMinArea * X * Y;
  Pose plane = region.base;
  std::size_t best = 0;
  for (int trial = 0; trial < kPlateTriples; ++trial) {
    const Vec3 &a = region.points[use[pick(random)]], &b = region.points[use[pick(random)]],
               &c = region.points[use[pick(random)]];
    Vec3 n = (b - a).cross(c - a);
    if (!(n.norm() > min_area)) continue;
    n.normalize();
    if (std::abs(n.dot(region.base.normal())) < std::cos(kPlateMaxTurn)) continue;
    std::size_t count = 0;
    for (std::size_t k = 0; k < use.size(); k += stride) count += std::abs((region.points[use[k]] - a).dot(n)) <= band;
    if (count > best)
      best = count, plane = Pose::from_axes(a, n.dot(region.base.normal()) < 0 ? -n : n,
                                            region.base.axis() - region.base.axis().dot(n) * n);
  }
  for (int round = 0; round < kPlateRefits; ++round) {
    const std::vector<std::size_t> on = within(plane);
    if (on.size() < kPlateMinPoints) return region.base;
    Vec3 m = Vec3::Zero();
    for (std::size_t i : on) m += region.points[i];
    m /= static_cast<double>(on.size());
    Mat3 C = Mat3::Zero();
    for (std::size_t i : on) C += (region.points[i] - m) * (region.points[i] - m).transpose();
    const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
    Vec3 n = es.eigenvectors().col(0);
    if (n.dot(region.base.normal()) < 0) n = -n;
    const bool settled = n.dot(plane.normal()) > std::cos(kPlateSettleTurn) &&
                         std::abs((m - plane.center).dot(n)) < kPlateSettleShift * band;
    plane = Pose::from_axes(m, n, region.base.axis() - region.base.axis().dot(n) * n);
    if (settled) break;
  }
  const std::vector<std::size_t> on = within(plane);
  const PatchFrame f = patch_frame(region.patch, plane);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (std::size_t i : on) {
    const Vec3 d = region.points[i] - f.c;
    x0 = std::min(x0, d.dot(f.e1)), x1 = std::max(x1, d.dot(f.e1)), y0 = std::min(y0, d.dot(f.e2)),
    y1 = std::max(y1, d.dot(f.e2));
  }
  const bool plate = on.size() > kPlateGain * static_cast<double>(own) && x1 - x0 >= kPlateSpan * X &&
                     y1 - y0 >= kPlateSpan * Y && plane.normal().dot(region.base.normal()) > std::cos(kPlateMaxTurn);
  return plate ? plane : region.base;
}

} // namespace ffit::starts
