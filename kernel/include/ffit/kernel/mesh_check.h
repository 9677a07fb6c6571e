/// \file
/// Validity checks of generated surfaces (digitized templates, swept surfaces). The decisions
/// (does a face pair intersect, is a face degenerate) use exact predicates.
#pragma once

#include <array>
#include <cstddef>
#include <vector>

#include "ffit/kernel/types.h"

namespace ffit {

/// What `check_surface` found.
struct SurfaceCheck {
  bool valid = false;                                         ///< the halfedge structure is valid (oriented, manifold)
  std::size_t degenerate_faces = 0;                           ///< faces with collinear vertices (exact test)
  std::size_t self_intersections = 0;                         ///< intersecting pairs of non-adjacent faces (exact test)
  std::vector<std::array<std::size_t, 2>> intersecting_faces; ///< those pairs, as face indices
  std::size_t boundary_loops = 0;                             ///< open rims
  /// For a closed mesh: its faces point away from the enclosed volume (exact orientation test
  /// at the extreme vertex). Always false for an open mesh.
  bool outward_oriented = false;
  /// It has no open rim.
  bool closed() const { return boundary_loops == 0; }
  /// Valid, without degenerate faces or self-intersections.
  bool ok() const { return valid && degenerate_faces == 0 && self_intersections == 0; }
};

/// Checks a surface mesh: halfedge validity (which implies consistent orientation), degenerate
/// faces, self-intersections, boundary loops and, for a closed mesh, outward orientation.
SurfaceCheck check_surface(const Mesh& mesh);

} // namespace ffit
