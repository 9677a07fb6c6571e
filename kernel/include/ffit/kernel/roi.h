/// \file
/// Region-of-interest selection (INTERFACE.md `--roi`): `sphere:X,Y,Z,R` or
/// `box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX`.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "ffit/kernel/types.h"

namespace ffit {

/// A region of interest. The default selects everything.
struct Roi {
  /// Its shape.
  enum class Kind { all, sphere, box };
  Kind kind = Kind::all;      ///< everything, a sphere or a box
  Vec3 center = Vec3::Zero(); ///< sphere center
  double radius = 0;          ///< sphere radius (> 0)
  Vec3 min = Vec3::Zero();    ///< box corner with the smallest coordinates
  Vec3 max = Vec3::Zero();    ///< box corner with the largest coordinates

  /// Whether `p` lies in the region (boundary included).
  bool contains(const Vec3& p) const;

  /// Parses `sphere:X,Y,Z,R` or `box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX`.
  /// \throw InvalidArgument naming the text and what is wrong with it (unknown kind, wrong count
  ///   of numbers, a number that does not parse or is not finite, R <= 0, MIN > MAX).
  /// `name` names the text in messages (the tool's "--roi").
  static Roi parse(const std::string& text, const std::string& name = "the region of interest");
};

/// The smallest region ffit fits or measures: fewer points than this is an error.
constexpr std::size_t min_region_points = 10;

/// The sub-geometry inside `roi`: the points inside (in input order, with their normals) and the
/// faces whose three vertices are all inside, re-indexed. `indices` (if given) receives, for each
/// selected point, its index in `geometry`.
/// \throw InvalidInput naming `source` when fewer than `min_region_points` points are selected.
Geometry select_region(const Geometry& geometry, const Roi& roi, const std::string& source,
                       std::vector<std::size_t>* indices = nullptr);

/// How the region of an input was taken (`region_of`).
struct RegionSampling {
  /// "points" (a point set's own points), "vertices" (a mesh whose vertices are dense enough) or
  /// "area" (a mesh's faces sampled by area, with its vertices)
  std::string method = "points";
  std::size_t vertices = 0; ///< the input's points in the region
  std::size_t faces = 0;    ///< the mesh's faces that meet the region
  std::size_t samples = 0;  ///< points drawn on them inside the region
  double area = 0;          ///< the area of the faces that meet the region (input units)
  /// the triangles of the surface cut to the region (`region_of`'s `surface`; 0 when not asked)
  std::size_t surface_faces = 0;
  double surface_area = 0; ///< their area (input units): the region's own area
};

/// The region of an input as a fit sees it. A point set: its points inside `roi`
/// (`select_region`). A mesh is a surface, not its vertices (a CAD mesh's large flat triangles
/// have vertices only along their edges and rims): its faces that meet `roi` are sampled by area,
/// `target` points over their area (each face's share drawn from a generator seeded by its index,
/// so the region is the same on every run), those inside `roi` kept with the vertices inside it,
/// each with its face's normal (a vertex with its own); a mesh with at least `target / 2` vertices
/// inside `roi` is dense enough and keeps its vertices alone. `how` (if given) says which.
/// `surface` (if given) receives a mesh's surface cut to `roi`, a triangle soup, for the distances
/// to the region (`prepare_region`): a box cuts its faces exactly (each face's polygon inside
/// the box, in triangles), a sphere to a tenth of the samples' spacing (a face across it split in
/// four until its sides are below that; each piece kept where its centroid is inside). A point
/// set's is empty.
/// \throw InvalidInput naming `source` when fewer than `min_region_points` points result.
Geometry region_of(const Geometry& input, const Roi& roi, const std::string& source, std::size_t target = 20000,
                   RegionSampling* how = nullptr, Geometry* surface = nullptr);

} // namespace ffit
