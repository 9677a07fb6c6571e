/// \file
/// The swept surface of a track: the instances interpolated by a B-spline
/// (their centers, normals and intrinsic parameters) and swept into one triangle mesh: at each
/// sample of the path the instance of the interpolated parameters, and its kind's cross-section
/// evaluated on it, assembled and oriented by CGAL's Polygon Mesh Processing.
#pragma once

#include "ffit/extend/track.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"

namespace ffit {

/// How densely the swept surface samples the track.
struct SweepOptions {
  int per_step = 4;    ///< cross-sections per step of the track
  int around = 32;     ///< vertices around a closed cross-section (a tube's circle)
  int across = 25;     ///< vertices across an open one (a ridge's)
  double extent = 1.5; ///< an open cross-section spans this many widths either side of the path (a ridge's crest)
};

/// The swept surface through a track's instances. A tube is its wall (circles in
/// rotation-minimizing frames, faces pointing away from the axis), closed into a ring when the
/// track closed, open-ended otherwise; a ridge is the strip `h phi(y / w)` across its path, faces
/// along its normal. Consistently oriented, no degenerate faces.
/// A tree's (`Track::branches`) holds every branch's surface, each swept on its own.
/// \throw InvalidArgument for a track of fewer than 2 steps (3 when closed).
/// \throw Interrupted when a stop is asked.
Mesh swept_surface(const Track& track, const SweepOptions& options = {});

} // namespace ffit
