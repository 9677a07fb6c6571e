/// \file
/// The swept surface of a track (issue 4, point 3): the instances interpolated by a B-spline
/// (a tube's centers and radii; a ridge's centers, normals, heights and half-widths) and swept
/// into one triangle mesh, assembled and oriented by CGAL's Polygon Mesh Processing.
#pragma once

#include "ffit/extend/track.h"
#include "ffit/kernel/types.h"

namespace ffit {

/// How densely the swept surface samples the track.
struct SweepOptions {
  int per_step = 4;     ///< cross-sections per step of the track
  int around = 32;      ///< tube: vertices around each circle
  int across = 25;      ///< ridge: vertices across each cross-section
  double extent = 1.5;  ///< ridge: the cross-section spans this many half-widths either side of the crest
};

/// The swept surface through a track's instances. A tube is its wall (circles in
/// rotation-minimizing frames, faces pointing away from the axis), closed into a ring when the
/// track closed, open-ended otherwise; a ridge is the strip `h phi(y / w)` across its path, faces
/// along its normal. Consistently oriented, no degenerate faces.
/// \throw InvalidArgument for a track of fewer than 2 steps (3 when closed).
Mesh swept_surface(const Track& track, const SweepOptions& options = {});

} // namespace ffit
