/// \file
/// A centred, scaled frame for a set of points (`world = offset + scale * local`), robust to
/// isolated far points and computed without overflow or underflow at any magnitude a double
/// holds, so that work done in the frame is equally conditioned at 1e-200 and at 1e200, and a
/// glitch far off (a `0,0,0` in a scan with UTM coordinates) does not set it.
#pragma once

#include <string>
#include <vector>

#include "ffit/kernel/types.h"

namespace ffit {

/// A centred, scaled frame: `world = offset + scale * local`.
struct Frame {
  Vec3 offset = Vec3::Zero(); ///< the world position of the local origin
  double scale = 1;           ///< world units per local unit (> 0)

  /// A world point in the frame (exact for points near the origin, as far from it as they may be).
  Vec3 to_local(const Vec3& world) const {
    const Vec3 d = world - offset; // exact for nearby points, as far from the origin as they may be
    return d.allFinite() ? Vec3(d / scale) : Vec3(world / scale - offset / scale);
  }
  /// A local point in the world.
  Vec3 to_world(const Vec3& local) const { return offset + scale * local; }
  /// Whether it leaves every point as it is (`working_frame` of data of moderate magnitude).
  bool identity() const { return scale == 1 && offset.isZero(0); }
};

/// How far a point may lie from the middle of the others, in frame scales (the median distance):
/// beyond it a point is a placeholder or a glitch, not a measurement of the same surface.
constexpr double far_point_limit = 1e12;

/// The frame of `points`: the coordinate-wise median as origin, the median distance to it as
/// scale (the largest distance when more than half the points sit on the median; 0 when all are
/// identical, which `scale` reports as 0). Distances are formed as `m * |d / m|` (m the largest
/// coordinate difference), so no square overflows or underflows.
Frame robust_frame(const std::vector<Point>& points);
/// The same for points given as vectors.
Frame robust_frame(const std::vector<Vec3>& points);

/// The frame to compute in for points of their magnitude: the identity where their squares fit a
/// double with room to spare (every coordinate within 1e100, their `robust_frame`'s scale above
/// 1e-100, or all of them equal), else their `robust_frame`, so that no square overflows or
/// underflows. Every entry point that measures distances works in it, its numbers scaled back:
/// below those magnitudes the answers are those of the data's own coordinates.
Frame working_frame(const std::vector<Point>& points);
/// The same for points given as vectors.
Frame working_frame(const std::vector<Vec3>& points);

/// `g` in `frame`: its points moved and scaled (normals and faces stay).
Geometry in_frame(Geometry g, const Frame& frame);

/// The distance between two points without overflow or underflow (infinite only where a
/// coordinate difference itself is).
double safe_distance(const Vec3& a, const Vec3& b);

/// \throw InvalidInput naming `source` for the first point farther than `far_point_limit` frame
///   scales from the frame's origin: "point 7 (1e+30, 0, 0) lies 4.3e+29 times the scan's
///   typical distance from its middle: ...".
void check_far_points(const std::vector<Point>& points, const Frame& frame, const std::string& source);

} // namespace ffit
