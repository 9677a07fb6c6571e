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
  Kind kind = Kind::all; ///< everything, a sphere or a box
  Vec3 center = Vec3::Zero(); ///< sphere center
  double radius = 0;          ///< sphere radius (> 0)
  Vec3 min = Vec3::Zero();    ///< box corner with the smallest coordinates
  Vec3 max = Vec3::Zero();    ///< box corner with the largest coordinates

  /// Whether `p` lies in the region (boundary included).
  bool contains(const Vec3& p) const;

  /// Parses `sphere:X,Y,Z,R` or `box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX`.
  /// \throw InvalidArgument naming the text and what is wrong with it (unknown kind, wrong count
  ///   of numbers, a number that does not parse or is not finite, R <= 0, MIN > MAX).
  static Roi parse(const std::string& text);
};

/// The smallest region ffit fits or measures: fewer points than this is an error.
constexpr std::size_t min_region_points = 10;

/// The sub-geometry inside `roi`: the points inside (in input order, with their normals) and the
/// faces whose three vertices are all inside, re-indexed. `indices` (if given) receives, for each
/// selected point, its index in `geometry`.
/// \throw InvalidInput naming `source` when fewer than `min_region_points` points are selected.
Geometry select_region(const Geometry& geometry, const Roi& roi, const std::string& source,
                       std::vector<std::size_t>* indices = nullptr);

} // namespace ffit
