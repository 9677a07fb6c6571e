// Brute-force closest-point engines for bench_queries: every triangle, scalar and vectorised.
// Their own translation unit (brute_force.cpp, no CGAL) is compiled with -fno-trapping-math,
// which GCC needs to if-convert the vectorised loop's selects.
#pragma once

#include <vector>

#include "ffit/kernel/types.h"

namespace ffit::bench {

/// Scalar: ffit's closest point on each triangle (Ericson's Voronoi regions, distance/src/triangle.h).
class ScalarBrute {
 public:
  /// `corners`: three a triangle.
  explicit ScalarBrute(std::vector<Vec3> corners) : c_(std::move(corners)) {}
  double squared_distance(const Vec3& p) const;

 private:
  std::vector<Vec3> c_;
};

/// Vectorised: the triangles as structure-of-arrays (corner a, edges u = b - a, v = c - a,
/// w = c - b, unit normal, inverse squared edge lengths, inverse Gram matrix) and a branch-free
/// squared distance (the face's plane where the projection falls inside, else the nearest of the
/// three edges) in a loop GCC vectorises at -O3 (SSE2: two doubles a vector).
class VectorBrute {
 public:
  explicit VectorBrute(const std::vector<Vec3>& corners);
  double squared_distance(const Vec3& p) const;

 private:
  std::size_t n_ = 0;
  std::vector<double> rows_;       // row r of triangle i at rows_[r * n_ + i]
  mutable std::vector<double> d2_; // per-triangle squared distances of the last query
};

} // namespace ffit::bench
