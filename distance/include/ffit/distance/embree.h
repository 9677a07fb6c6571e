/// \file
/// An optional distance back end on Embree 3 (`rtcPointQuery` over Embree's BVH): the fastest
/// CPU closest-point engine we know of, offered behind the same `DistanceField` interface as the
/// CGAL AABB tree. Built only with `-DFFIT_WITH_EMBREE=ON` (Debian's `libembree-dev`); off by
/// default, and the CGAL back end is always there. This header includes no Embree header.
///
/// Embree's BVH holds single-precision vertices: the triangles are stored relative to the
/// centre of their bounding box (so coordinates far from the origin lose nothing to it), the
/// BVH only prunes, and every candidate triangle's closest point is computed in double precision
/// from a double copy. The search radius is rounded up when it shrinks, so pruning never drops
/// a triangle that is nearer in double precision by more than the float rounding of the BVH's
/// boxes (about 1e-7 of the mesh's size).
#pragma once

#include <memory>
#include <vector>

#include "ffit/distance/distance.h"

namespace ffit {

/// Distance to the nearest point of a triangle mesh or soup, answered by Embree's `rtcPointQuery`.
/// Degenerate (collinear) triangles are left out, as in `MeshDistance`.
class EmbreeMeshDistance final : public DistanceField {
 public:
  /// \pre `geometry` has at least one non-degenerate face.
  /// \throw InvalidArgument if ffit was built without Embree (see `available()`).
  explicit EmbreeMeshDistance(const Geometry& geometry);
  ~EmbreeMeshDistance() override;
  Closest closest(const Vec3& query) const override;
  /// Number of triangles in the BVH (the non-degenerate faces).
  std::size_t face_count() const;
  /// Whether this build of ffit has the Embree back end (`FFIT_WITH_EMBREE`).
  static bool available();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Distance to the nearest point of a point set, answered by Embree's `rtcPointQuery` over its BVH
/// of the points (each a box a little larger than its float rounding, so that the BVH's float
/// boxes hold the double-precision point: for queries near the set, within a few of its extents,
/// pruning never drops the nearest); the distances are computed in double precision.
class EmbreePointSetDistance final : public DistanceField {
 public:
  /// \pre `points` is not empty. \throw InvalidArgument if ffit was built without Embree.
  explicit EmbreePointSetDistance(const std::vector<Point>& points);
  ~EmbreePointSetDistance() override;
  Closest closest(const Vec3& query) const override;
  /// The number of points.
  std::size_t size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ffit
