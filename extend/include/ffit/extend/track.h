/// \file
/// Extendable templates (the paper's Algorithm 2), of the types with an extendable kind: fit an
/// instance at a start point, then predict the next instance's pose (linear extrapolation or a
/// B-spline through the poses so far), refit it on the data near the prediction, and go on until
/// the fit fails (the gate), the data ends, the path closes on its start, or a step limit.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// How the next instance's pose is predicted.
enum class Estimator {
  linear, ///< the last instance moved one step along its axis
  bspline ///< a B-spline through the last centers, continued to second order; its tangent is the axis
};
/// "linear" or "bspline".
std::string to_string(Estimator e);
/// \throw InvalidArgument for anything but "linear" or "bspline".
Estimator estimator_from_string(const std::string& name);

/// One instance of the track: the template fitted there (a tube's segment whose length is the
/// step, or a ridge on the strip it was fitted on), in the data's units, and how its
/// fit went. `center` and `axis` are the track's path (the instance's center, and its axis turned
/// the way the track runs); every other number is the instance's, by its parameter names.
struct TrackStep {
  int index = 0;                                   ///< position along the track, 0 at its first end
  Vec3 center = Vec3::Zero();                      ///< the instance's center, on the path
  Vec3 axis = Vec3::UnitX();                       ///< unit, pointing along the track
  std::shared_ptr<const FeatureTemplate> instance; ///< the fitted instance (world units)
  double objective = 0;        ///< mean of the points' |distance| to the instance, each capped at 3 noise levels
  int iterations = 0;          ///< BFGS iterations of this instance's fit
  double prediction_error = 0; ///< distance from the estimator's predicted center to the refitted one
  std::size_t points = 0;      ///< data points in its local region
  double time_s = 0;           ///< the step's time

  /// An intrinsic parameter of the instance by its name in docs/templates.md (a tube's "radius_u" and
  /// "radius_v", a ridge's "height" and "half_width"), or the mean of those a scale alias names (a
  /// tube's "radius"). \throw InvalidArgument for a name it does not have.
  double value(const std::string& name) const;
  /// The width that sets the region: the instance's first extent (a tube's major semi-axis
  /// `radius_u`, a ridge's half-width).
  double width() const;
  /// The size that sets the step (0.8 of it, docs/templates.md): a tube's mean radius (its
  /// `radius`), a ridge's half-width.
  double local_radius() const;
  /// The instance's normal (a ridge's base normal; a tube's, the direction its frame carries).
  Vec3 normal() const { return instance ? instance->pose().normal() : Vec3::UnitZ(); }
};

/// Options of `track_tube`.
struct TrackOptions {
  Estimator estimator = Estimator::bspline; ///< how the next pose is predicted
  std::optional<Vec3> direction;            ///< the direction to track in from the start; none: both ways
  double step = 0; ///< advance per step; 0: 0.8 times the local radius (a tube's mean radius, a ridge's half-width) of
                   ///< the last step
  double gate = 0; ///< stop when a step's objective exceeds it; 0: 2.5 noise levels
  int max_steps = 500;    ///< steps per direction
  int bspline_window = 8; ///< centers the B-spline runs through (it needs 5; before, the linear estimator is used)
  bool warm_start = true; ///< start each step's BFGS from the last step's inverse Hessian
  /// The engine of the ridge start's recognition (Algorithm 1 on balls about the start); the
  /// local regions are kd-tree range searches and the refits the instances' own distances, on
  /// either engine.
  Engine engine = Engine::cgal;
  /// Follow a tube's branches (the whole tree from a start anywhere in it): where a track ends at
  /// the gate or where its data ends, or a tube leaves its side, the tubes there are tracked too
  /// (`Track::branches`). A closed track (a loop, a crossing gone straight through) is not
  /// searched from. Off: one track, as before trees (`extend --no-branches`).
  bool branches = true;
  /// Called after each step with the step and the number of steps so far (for progress output).
  std::function<void(const TrackStep&, int)> progress;
  /// The call's progress callback and thread limit (control.h): the steps so far against the most
  /// it may take (`max_steps` each way), 1 when it ends; its false stops the track (`Interrupted`).
  CallControl control;
};

/// Checks every option against its range (a step and a gate of 0 or more, 1 to 100,000 steps, a
/// B-spline window of 5 or more, a direction other than zero). `track_tube` and `track_ridge`
/// call it. \throw InvalidArgument naming the option, its value and its range.
void validate(const TrackOptions& options);

/// Why a track ended at one end.
enum class TrackStop {
  none,        ///< it was not tracked that way (a track with a direction, or one that closed ahead)
  gate,        ///< a step's objective passed the gate, or its refit was not the predicted instance
  left_region, ///< the data ended (few points ahead, even in a longer region)
  max_steps,   ///< the step limit
  closed_loop, ///< the path came back to its start (or onto the way ahead)
  junction     ///< a branch ran into a tube already tracked (its parent, where it leaves it)
};
/// "", "gate", "left_region", "max_steps", "closed_loop", "junction" (the reports' words).
std::string to_string(TrackStop stop);

/// One branch of a tracked tree of tubes.
struct TrackBranch {
  int id = 0;                   ///< its index in `Track::branches`; 0 for the first (the track's own steps)
  int parent = -1;              ///< the branch it leaves; -1 for the first
  std::vector<TrackStep> steps; ///< in order from its junction outwards (the first branch's: `Track::steps`)
  TrackStop stopped_because = TrackStop::none; ///< why it ended at its far end
  TrackStop stopped_inward = TrackStop::none;  ///< why it ended towards its parent (`junction` where it met it)
  std::string stop_detail;                     ///< why it ended at its far end, in words (`Track::stop_detail`)
};

/// Where branches meet.
struct TrackJunction {
  Vec3 center = Vec3::Zero(); ///< between the parent's end (or side) and the branches' first steps
  std::vector<int> branches;  ///< the branches that meet there, the parent first
};

/// A track: the instances of an extendable type along a path, or a tree of such paths.
struct Track {
  /// The tracked type, one with an extendable kind (`ffit/extend/extendable.h`): set by the
  /// tracker; a track built by hand names it (`deform` refuses a type tracks do not follow).
  TemplateType type{};
  std::vector<TrackStep> steps; ///< in order along the path
  /// Why the track ended ahead (gate, left_region, max_steps, closed_loop: where it branches,
  /// why its first branch stopped before the tree was grown; `TrackBranch` says `junction`).
  TrackStop stopped_because = TrackStop::none;
  TrackStop stopped_back = TrackStop::none; ///< the same for the way back from the start (none when tracked one way)
  /// Why, in words, where it says more than the word: the step that failed and the check it
  /// failed (its objective over the gate, its width jumping, its crest off the data, ...), or
  /// where the data ended; empty where nothing is said.
  std::string stop_detail;
  std::string stop_detail_back; ///< the same for the way back
  bool closed = false;          ///< the path closed on its start
  double noise = 0;             ///< noise estimated at the start (data units)
  double step = 0; ///< the advance per step at the start (each step's is 0.8 of its local radius unless one was given)
  double gate = 0; ///< the gate used
  double length = 0; ///< length of the polyline through the centers (closed: with the closing segment)
  double time_s = 0; ///< the whole track's time
  /// Every branch of a tube that branches (the first is `steps`), in the order found; empty for
  /// a track that does not branch.
  std::vector<TrackBranch> branches;
  std::vector<TrackJunction> junctions; ///< where the branches meet; empty for a track that does not branch
  /// The tree's search stopped at `kMaxTreeBranches` branches: the tree may hold more.
  bool branch_limit = false;
};

/// The most branches a tree's search follows (`Track::branch_limit` says when it stopped there).
constexpr std::size_t kMaxTreeBranches = 512;

/// A copy of a track moved by the similarity `world = o + s R local`: centers, axes and instances.
Track transformed(const Track& track, const Mat3& R, const Vec3& o, double s);

/// A track in a frame, `world = offset + scale * local` undone, as `to_frame` of a template
/// (templates.h): moved first and scaled, in two factors where `1 / scale` overflows.
Track to_frame(const Track& track, const Vec3& offset, double scale);

/// Tracks a tube through `data` from `start` (a point on or inside the tube).
/// \throw InvalidInput naming `source` when no tube can be fitted at the start (too few points
///   near it). A tube at the start seen less than 5 twelfths of the way round (a plane), or whose
///   points about it are not mostly its wall (under 75% of those within 1.5 radii of its center
///   within a fifth of a radius of the cylinder: a sphere's middle), is a track of that one step,
///   stopped at the `gate` both ways (`Track::stop_detail` says which).
Track track_tube(const PointSetDistance& data, const Vec3& start, const TrackOptions& options = {},
                 const std::string& source = "input");

/// Tracks a ridge (or a groove) of a surface in `data` from `start` (a point on or near its
/// crest). The first instance is the ridge of Algorithm 1's ridge-versus-plane test (`recognize`)
/// on balls of growing size around the start, confirmed on a ball about its crest where the
/// start's balls were too small; the steps refit pose, height and half-width on strips across
/// the ridge, and a step whose crest is off the data or whose height is beyond its points'
/// spread stops the track (`gate`, `Track::stop_detail` says which).
/// \throw InvalidInput naming `source` when no ridge fits near the start, or the data does not
///   support the one fitted there (its crest off the data, its height beyond the data's spread).
Track track_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& options = {},
                  const std::string& source = "input");

/// Tracks a tube through the points `points` from `start`, as the overload on a search tree, in
/// the points' `working_frame` (frame.h): at magnitudes whose squares a double cannot hold
/// (coordinates beyond 1e100, spacings below 1e-100) the track runs in a frame of the data and
/// comes back in the points' coordinates, as do `options.step`, `options.gate` and the steps
/// `options.progress` sees. This is what `ffit extend` and `ffit::cgal::track_tube` call.
/// \throw InvalidInput naming `source` as the overload on a search tree, and for a point farther
///   than `far_point_limit` typical distances from the others (frame.h).
Track track_tube(const std::vector<Point>& points, const Vec3& start, const TrackOptions& options = {},
                 const std::string& source = "input");

/// Tracks a ridge of the points `points` from `start`, in their working frame as `track_tube` on
/// points. \throw InvalidInput as `track_ridge` on a search tree, and for a point far off.
Track track_ridge(const std::vector<Point>& points, const Vec3& start, const TrackOptions& options = {},
                  const std::string& source = "input");

} // namespace ffit
