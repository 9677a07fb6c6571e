#include "ffit/distance/sampling.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_set>

#include "ffit/distance/distance.h"
#include "ffit/kernel/numeric.h"

namespace ffit {
namespace {

// A number in [0, 1) from an index (splitmix64's finalizer): the same for the same index in every run.
double unit_hash(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  x ^= x >> 31;
  return static_cast<double>(x >> 11) * 0x1.0p-53;
}

// A cell's key: 21 bits a coordinate (a grid of two million cells a side).
std::uint64_t cell_key(const Vec3& p, double cell) {
  std::uint64_t key = 0;
  for (int a = 0; a < 3; ++a) {
    const double c = std::clamp(std::floor(p[a] / cell), -1048576.0, 1048575.0);
    key = key << 21 | (static_cast<std::uint64_t>(static_cast<std::int64_t>(c)) & 0x1fffff);
  }
  return key;
}

} // namespace

SurfaceSampling surface_sampling(const std::vector<Vec3>& points, const std::vector<double>& kth) {
  SurfaceSampling out;
  if (kth.empty()) return out;
  const double q10 = quantile(kth, 0.1), q50 = median(kth), q90 = quantile(kth, 0.9);
  out.kth = q50;
  out.dense_parts = q10 < dense_share_of_kth * q50;
  if (!(q50 < dense_share_of_kth * q90)) return out;
  std::vector<Vec3> dense;
  std::vector<std::size_t> sparse;
  for (std::size_t i = 0; i < kth.size() && i < points.size(); ++i) {
    if (kth[i] > q50 / dense_share_of_kth)
      sparse.push_back(i);
    else
      dense.push_back(points[i]);
  }
  if (dense.empty() || static_cast<double>(sparse.size()) < 0.1 * static_cast<double>(kth.size())) return out;
  const PointSetDistance to_dense(dense);
  std::vector<double> apart, rest;
  for (std::size_t i : sparse) {
    apart.push_back(to_dense.closest(points[i]).distance / kth[i]);
    rest.push_back(kth[i]);
  }
  if (!(median(apart) > 5)) return out;
  out.kth = median(rest);
  out.dense_parts = true;
  return out;
}

std::vector<std::size_t> thin_dense_parts(const std::vector<Vec3>& points, const LargeVector<double>& kth,
                                          double typical) {
  if (!(typical > 0)) return {};
  const double bound = dense_share_of_kth * typical;
  std::size_t dense = 0;
  for (double d : kth) dense += d < bound;
  if (!(static_cast<double>(dense) > thinned_share * static_cast<double>(points.size()))) return {};
  std::unordered_set<std::uint64_t> taken;
  std::vector<std::size_t> kept;
  kept.reserve(points.size() - dense);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double share = 3 * (kth[i] / typical) * (kth[i] / typical);
    if (!(kth[i] < bound) || taken.insert(cell_key(points[i], typical)).second || unit_hash(i) < share)
      kept.push_back(i);
  }
  if (kept.size() == points.size()) kept.clear();
  return kept;
}

} // namespace ffit
