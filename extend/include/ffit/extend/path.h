/// \file
/// The interpolated path of a track: its instances joined by a B-spline (their centers, normals
/// and intrinsic parameters), sampled densely, with rotation-minimizing frames and arc length. The swept surface is
/// built on it, and `deform` maps points to coordinates along it.
#pragma once

#include <vector>

#include "ffit/extend/track.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"
#include "ffit/templates/shapes.h"

namespace ffit {

/// Samples of a track's path. A closed path's samples run once around; the segment from the
/// last sample back to the first closes it.
struct TrackPath {
  TemplateType type{};                     ///< the tracked type (`track_path` sets the track's)
  bool closed = false;                     ///< the track closed
  std::vector<Vec3> centers;               ///< the path's samples
  std::vector<double> radii;               ///< the instances' width (`TrackStep::width`: a tube's r, a ridge's w)
  std::vector<Vec3> normals;               ///< the instances' normal, square to the tangent
  std::vector<Eigen::VectorXd> intrinsics; ///< the instances' intrinsic parameters (in their kind's order)
  std::vector<CurveFrame> frames;          ///< rotation-minimizing frames of the centers
  std::vector<double> arc;                 ///< arc length of each sample from the first (polyline)

  /// The number of samples.
  std::size_t size() const { return centers.size(); }
  /// The length of the polyline (closed: with the closing segment).
  double length() const;
  /// Recomputes `frames` (rotation-minimizing, the first frame's normal kept as near as it can
  /// be to `first_normal` when given) and `arc` after `centers` changed.
  void update(const Vec3* first_normal = nullptr);
};

/// The path through a track's instances: `per_step` samples a step.
/// \throw InvalidArgument for a track of fewer than 2 steps (3 when closed) or `per_step` < 1.
/// \throw Interrupted when a stop is asked.
TrackPath track_path(const Track& track, int per_step = 4);

} // namespace ffit
