/// \file
/// An extendable type's home in Algorithm 2. Everything particular to one type a track follows
/// is an `ExtendableKind`: how its first instance is found about a start, where an instance's data
/// lies, how an instance is refitted there (a tube's section), what its data must show (a tube's
/// wall seen round at the start, a ridge's crest on the data), how its intrinsics are carried on
/// to the next prediction (a tube's loft), and how a track of it is edited. The driver (track.h)
/// speaks of instances and predictions only; the kinds are found by type in one registry
/// (`extendable_kind`), and each lives with its type (templates/src/TYPE_track.cpp).
///
/// The functions in `ffit::instances` are what the driver and the kinds share: instances moved,
/// laid out a step long and refitted.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ffit/distance/distance.h"
#include "ffit/extend/deform.h"
#include "ffit/extend/track.h"
#include "ffit/templates/kind.h"

namespace ffit {

/// What a refit of an instance moves besides its pose.
enum class Intrinsics {
  free,     ///< every intrinsic parameter
  held,     ///< none: the intrinsics are held as they are
  one_scale ///< the extents by one common factor (a tube's section kept in shape, a circle kept round)
};

/// What one step's fit hands the next: BFGS's final inverse Hessian (the next local problem is
/// nearly the same, in the same coordinates: each is set in the frame of its predicted instance,
/// whose normal is carried along the path).
struct WarmStart {
  Eigen::MatrixXd inverse_hessian; ///< BFGS's last inverse Hessian, or empty
};

/// An instance refitted to points.
struct InstanceFit {
  std::shared_ptr<FeatureTemplate> instance; ///< the refitted instance (world units)
  double loss = 0;                           ///< mean Welsch loss, in units of c/2 (0 perfect, 1 every point far)
  int iterations = 0;                        ///< BFGS iterations
};

/// What instances are made of and how they are refitted, for the driver and the kinds.
namespace instances {

/// A pose with `axis` as its axis exactly and the normal nearest `normal_hint` square to it.
Pose pose_along(const Vec3& center, const Vec3& axis, const Vec3& normal_hint);

/// An instance moved to a pose, its intrinsics kept; a patch (a ridge's strip) centred on it
/// along its axis.
std::shared_ptr<FeatureTemplate> moved(const FeatureTemplate& t, const Pose& pose);

/// A copy of an instance a step long (`TemplateKind::set_segment_length`: a tube's segment, a
/// ridge's strip).
std::shared_ptr<FeatureTemplate> with_length(const FeatureTemplate& t, double step);

/// The step from an instance: the options' one, else 0.8 of its local radius (docs/templates.md).
double step_for(const TrackOptions& options, const TrackStep& step);

/// Refits an instance to points with Welsch's loss `1 - exp(-d^2 / c^2)` of the instance's
/// `surface_distances`, in the frame of `start`: the origin's offsets across the axis and along
/// the normal (it does not slide along the path), a small rotation, and the intrinsics `mode`
/// frees (a height as an offset, an extent through its logarithm), lengths in units of `width`
/// (of the size 1 at any scale of the data, as BFGS's tolerances expect). A rotation that leaves
/// the instance the same (a tube's, about its axis) has no gradient and stays 0. `warm`
/// (optional) is read and updated. The parameters past the intrinsics (a curved base's) are held.
InstanceFit refit(const std::vector<Vec3>& world, const FeatureTemplate& start, double width, double c,
                  WarmStart* warm = nullptr, Intrinsics mode = Intrinsics::free);

/// The data's points of the given indices.
std::vector<Vec3> gather(const PointSetDistance& data, const std::vector<std::size_t>& indices);

/// The points within `half_length` of `center` along `axis` and within `reach` of the axis.
std::vector<Vec3> about_axis(const PointSetDistance& data, const Vec3& center, const Vec3& axis, double half_length,
                             double reach);

} // namespace instances

/// An extendable type (see the file's comment). Its defaults are those of a type whose
/// instances need nothing beyond their own refit.
class ExtendableKind {
 public:
  virtual ~ExtendableKind() = default;

  /// The type it tracks.
  virtual TemplateType type() const = 0;
  /// The fewest points a scan must hold for a track.
  virtual std::size_t least_points() const = 0;
  /// Where a start must lie, for the message when it does not ("on or inside a tube").
  virtual std::string start_lies() const = 0;
  /// How many steps either way of its center an instance's region reaches.
  virtual double half_length_per_step() const = 0;
  /// Whether a track of it grows into a tree when `TrackOptions::branches` asks.
  virtual bool branches() const { return false; }

  /// The instance at `start` (its length 1: the driver lays it out a step long), with its center
  /// on the path across the start and its axis. \throw InvalidInput naming `source` where none fits.
  virtual TrackStep first_instance(const PointSetDistance& data, const Vec3& start, double spacing,
                                   const TrackOptions& options, const std::string& source) const = 0;
  /// The points of the data about an instance: within `half_length` along its axis, and (for a
  /// kind whose region is a cylinder) within `reach` of its widths across it.
  virtual std::vector<Vec3> region(const PointSetDistance& data, const TrackStep& step, double half_length,
                                   double reach) const = 0;
  /// `start`'s instance refitted to `points` with the robust scale `c` (`instances::refit`, on
  /// the start's width, by default).
  virtual InstanceFit refit(const std::vector<Vec3>& points, const TrackStep& start, double c, WarmStart* warm,
                            Intrinsics mode) const;
  /// Whether the instance's core (`in_core`) must stay covered by the data ahead of a step for
  /// the track to go on (a ridge's region keeps most of its points while half its foot is gone).
  virtual bool keeps_core() const { return false; }
  /// Whether a point lies in a step's core (all of its region by default): a test made once for
  /// the step, asked of each point of its region.
  virtual std::function<bool(const Vec3&)> in_core(const TrackStep& step) const;
  /// Why the data does not support a step (empty where it does): `points` its region, `noise`
  /// and `spacing` the data's. None by default.
  virtual std::string unsupported(const PointSetDistance& data, const std::vector<Vec3>& points, const TrackStep& step,
                                  double noise, double spacing) const;
  /// Why the first instance is not the type's (empty where it is), on the data about it over
  /// `slab` along its axis: a tube seen only on one side. None by default.
  virtual std::string not_at_start(const PointSetDistance& data, const TrackStep& first, double slab) const;
  /// The predicted instance's intrinsics carried on from the track so far (`so_far`, in order,
  /// the last current): a tube's section at its rate of change. Nothing by default.
  virtual void carry_on(FeatureTemplate& predicted, const std::vector<TrackStep>& so_far) const;
  /// Whether a fitted instance departs from the one some steps back (`earlier`) more than the
  /// type's own shape changes: a tube's section taking in a crossing's wall. No by default.
  virtual bool departs(const FeatureTemplate& fitted, const FeatureTemplate& earlier) const;
  /// The simpler instance a step is refitted from where its fit departs or fails (a tube's
  /// round section of the prediction's mean radius), or null for none (the default).
  virtual std::shared_ptr<FeatureTemplate> simpler(const FeatureTemplate& predicted) const;

  /// The points moved by edits of a track of this type (`deform` on a track, deform.h; `normals`
  /// one per point or none, checked). \throw InvalidArgument where the type's tracks cannot be
  /// edited (the default), InvalidEdit for an edit they do not have.
  virtual std::vector<Vec3> deform(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                                   const DeformOptions& options, const std::vector<Vec3>& normals) const;
};

/// The extendable kind of a type, or null for a type that is not tracked.
const ExtendableKind* extendable_kind(TemplateType type);

/// Tracks the extendable type `type` through `data` from `start` (`track_tube`, `track_ridge`).
/// \throw InvalidArgument for a type that is not tracked; as `track_tube` otherwise.
Track extend(TemplateType type, const PointSetDistance& data, const Vec3& start, const TrackOptions& options = {},
             const std::string& source = "");
/// Tracks `type` through the points `points` from `start`, in their working frame (frame.h), as
/// `track_tube` on points. \throw InvalidArgument for a type that is not tracked.
Track extend(TemplateType type, const std::vector<Point>& points, const Vec3& start, const TrackOptions& options = {},
             const std::string& source = "");

} // namespace ffit
