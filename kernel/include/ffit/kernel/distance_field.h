/// \file
/// The interface of every distance engine: the distance to a fixed geometry B, answered as
/// closest-point queries. The engines (a CGAL kd-tree for point sets, a CGAL AABB tree or
/// Embree for meshes) are in `ffit/distance/`; code that only asks distances (the template
/// types' objective terms, the fitter) takes this interface and works with any of them.
#pragma once

#include <atomic>
#include <cstddef>

#include "ffit/kernel/types.h"

namespace ffit {

/// The answer to a closest-point query.
struct Closest {
  Vec3 point = Vec3::Zero(); ///< the nearest point of B
  double distance = 0;       ///< |query - point|
  std::size_t index = 0;     ///< the nearest point's index (point set) or the face's (mesh)
};

/// The distance to a fixed geometry B. Queries are const and safe to run from several threads.
class DistanceField {
 public:
  virtual ~DistanceField() = default;
  /// The nearest point of B to `query`.
  virtual Closest closest(const Vec3& query) const = 0;
  /// The distance from `query` to B.
  double distance(const Vec3& query) const { return closest(query).distance; }
  /// Number of queries answered so far (for benchmarks and reports).
  std::size_t queries() const { return queries_.load(std::memory_order_relaxed); }

 protected:
  /// Counts one query (an engine calls it once per `closest`).
  void count_query() const { queries_.fetch_add(1, std::memory_order_relaxed); }

 private:
  mutable std::atomic<std::size_t> queries_{0};
};

} // namespace ffit
