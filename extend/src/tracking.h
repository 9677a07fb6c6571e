// What the driver of Algorithm 2 (track.cpp) and the tree grower (tree.cpp) share: an
// instance model over the data, one direction of a track, and the instances' geometry along it.
// Internal to the extend library.
#pragma once

#include <string>
#include <vector>

#include "ffit/extend/extendable.h"

namespace ffit::tracking {

// What Algorithm 2 needs from the type it tracks (its extendable kind) over one scan: where an
// instance's data lies and how it is refitted there, and the part of it that must stay covered
// ahead. Distances and refits are the instance's.
struct InstanceModel {
  const PointSetDistance& data;
  const ExtendableKind& kind;
  double half_length_per_step; // the local region reaches this many steps either way of the center
  double spacing;              // the data's point spacing (`point_spacing`)

  // (`reach`: a region about an axis reaches this many widths from it)
  std::vector<Vec3> region(const TrackStep& s, double half_length, double reach = 1.6) const;
  std::vector<double> distances(const std::vector<Vec3>& pts, const TrackStep& s) const;
  // Refits `start` on `pts` with the robust scale c: the instance, and the path's center and axis.
  TrackStep fit(const std::vector<Vec3>& pts, const TrackStep& start, double c, WarmStart* warm = nullptr,
                Intrinsics mode = Intrinsics::free) const;
  // The points of the instance's core (`ExtendableKind::in_core`) ahead of its center.
  std::size_t core_ahead(const std::vector<Vec3>& pts, const TrackStep& s) const;
  // The mean |distance| of the points, each capped at 3 noise levels.
  double objective(const std::vector<Vec3>& pts, const TrackStep& s, double noise) const;
};

// One direction of a track.
struct Direction1 {
  std::vector<TrackStep> steps; // after the start, in tracking order
  TrackStop stopped_because = TrackStop::none;
  std::string detail; // why, in words (`Track::stop_detail`)
  bool closed = false;
};

// How far a track has got: its steps so far, and the data's points its steps have passed (each
// step's region over the share of it a step advances: a region reaches `half_length_per_step`
// steps either way of its center).
struct TrackProgress {
  int steps = 0;
  double covered = 0;
};

// Tracks from `first` along `travel` until the track ends. `step` is the start's; unless
// `fixed_step`, each step is that times the last instance's local radius over the start's. A
// loop closes onto `other`'s steps (the way ahead's, on the way back); a track that runs into
// `avoid`'s instances ends there (a junction).
Direction1 track_one_way(const InstanceModel& model, const TrackStep& first, const Vec3& travel, double step,
                         bool fixed_step, double noise, double gate, const TrackOptions& o, TrackProgress& counter,
                         const std::vector<TrackStep>& other = {}, const std::vector<TrackStep>& avoid = {});

// The length of a step's instance along the path (a tube's segment, a ridge's strip).
double segment_length(const TrackStep& s);

// Whether a point lies inside one of the instances (within its segment and its local radius of
// its axis).
bool inside_any(const Vec3& p, const std::vector<TrackStep>& steps);

// Grows a track into the tree of its branches (tree.cpp).
void grow_tree(const InstanceModel& model, double spacing, const TrackOptions& o, const std::string& source,
               Track& track);

} // namespace ffit::tracking
