/// \file
/// The region of a scan a template is fitted to, as every template type sees it: its points in
/// a centred, scaled frame with the robust statistics the automatic starts and the types' own
/// objective terms read. `prepare_region` (`ffit/fitting/fit.h`) makes one; the distance
/// fields are engines behind the kernel's `DistanceField` interface.
#pragma once

#include <algorithm>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ffit/kernel/distance_field.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// A region prepared for fitting. All geometry is held in a centred, scaled frame
/// (`world = offset + scale * local`, RMS radius 1 over the points not detached), so fits are
/// equally conditioned at any size and far from the origin.
struct Region {
  std::vector<Vec3> points;  ///< local coordinates
  std::vector<Vec3> normals; ///< empty, or one unit normal per point (file or mesh normals)
  std::vector<char> outlier; ///< 1 for isolated points (10th neighbour beyond twice the median), else 0
  /// Points of the geometry left out as detached from the region: beyond 20 median distances of
  /// its median and beyond an empty gap as wide as the scan's reach before it (glitches,
  /// placeholders, another object: twenty copies of a 0,0,0 in a scan with UTM coordinates are
  /// each other's neighbours, but not the region's). A point the scan reaches without such a gap
  /// is data, however far from the median a dense cluster puts it.
  std::size_t detached = 0;
  /// Points of the geometry left out where a part of the region sampled at nine times the density
  /// of the rest or more held over a tenth of its points (a patch scanned again and again): that
  /// part thinned to about three times the density of the rest, so that it neither sets the
  /// region's spacing, noise and isolated points nor outweighs the rest of the surface in the fit.
  std::size_t thinned = 0;
  /// The geometry's index of each of `points` (empty: point i is the geometry's point i, nothing
  /// was left out).
  std::vector<std::uint32_t> source;
  Vec3 offset = Vec3::Zero(); ///< the world position of the local origin (the centroid)
  double scale = 1;           ///< world units per local unit
  Pose base;                  ///< robust base plane: a point on it, its normal, the in-plane major axis
  Patch patch;                ///< the region's footprint in the base plane (local units)
  double noise = 0;           ///< estimated noise (standard deviation, local units)
  double spacing = 0;         ///< median nearest-neighbour spacing (local units)
  /// the distance to `points`, or to the surface a mesh's region was sampled on (`surface_faces`)
  std::shared_ptr<const DistanceField> tree;
  /// the distance to the points not `outlier`, or to a mesh region's surface (as `tree`)
  std::shared_ptr<const DistanceField> inlier_tree;
  /// the triangles of the mesh's surface `tree` measures to; 0 when it measures to the points
  std::size_t surface_faces = 0;

  /// A local point in the world.
  Vec3 to_world(const Vec3& local) const { return offset + scale * local; }
  /// A world point in the region's frame.
  Vec3 to_local(const Vec3& world) const { return (world - offset) / scale; }
};

/// The smaller side of a patch.
inline double patch_size(const Patch& p) { return std::min(p.length_x, p.length_y); }

/// Which objective a fit minimizes (FITTING-NOTES.md).
enum class Direction {
  reverse, ///< data to template, M(R, T^I) (the default: unbiased, FITTING-NOTES.md)
  forward  ///< the paper's M(T^I, R) - lambda M(T^O, R)
};
/// "reverse" or "forward".
std::string to_string(Direction d);
/// \throw InvalidArgument for anything but "reverse" or "forward".
Direction direction_from_string(const std::string& name);

} // namespace ffit
