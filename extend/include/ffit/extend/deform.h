/// \file
/// Shape control: the fitted template as a handle on the scan. Every point of the
/// fitted region gets template coordinates, the template's parameters change, and the points go
/// back from their coordinates under the new parameters; points outside the region stay, and a
/// smooth falloff at the region's border leaves no step.
///
/// Coordinates:
/// - bump, ridge and step: the local frame's `(x, y)` and the offset `z - z_T(x, y)` from the
///   template's height field; an edit changes `z_T` (the points move along the normal). A step's
///   height moves each point by the change times the level share at its foot on the fitted
///   profile (a sharp step's riser stretches with it).
/// - hole: the elliptic radius and angle about the hole's center, in the base plane; the rim
///   moves to the new ellipse and the plate around it follows, the motion fading out before the
///   patch's border; points inside the old hole (its wall) scale with it, and with the depth.
/// - tube (an extended track): the position along the interpolated path (a sample index and the
///   fraction to the next), the offset along the path's tangent there, and the offsets across it
///   in the path's rotation-minimizing frame (turned to the section's axis where the sections
///   are elliptic) relative to the local semi-axes.
/// - ridge (an extended track): the position along the path of the crest's foot, the offset along
///   its tangent, the offset `y` across it in the base and the offset from the ridge's profile
///   along the interpolated normal, `z - h phi(y / w)`.
#pragma once

#include <string>
#include <vector>

#include "ffit/extend/track.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// One edit. Edits compose in order.
struct Edit {
  /// What an edit does.
  enum class Kind { scale, wave, straighten };
  Kind kind = Kind::scale; ///< what it does
  std::string parameter;   ///< scale: `radius`, `height`, `radius_u`, `radius_v`, `half_width` or `depth`
  double factor = 1;       ///< scale: the new value over the old (> 0)
  double amplitude = 0;    ///< wave: sideways displacement of the path, data units
  double wavelength = 0;   ///< wave: along the path's arc length, data units (> 0)

  /// Multiplies a parameter by `factor`.
  static Edit scale(const std::string& parameter, double factor) { return {Kind::scale, parameter, factor, 0, 0}; }
  /// Waves a tube's path sideways.
  static Edit wave(double amplitude, double wavelength) { return {Kind::wave, "", 1, amplitude, wavelength}; }
  /// Unrolls a tube's path.
  static Edit straighten() { return {Kind::straighten, "", 1, 0, 0}; }
};

/// Options of `deform`.
struct DeformOptions {
  /// The falloff band at a patch's border (a type fitted in a region), as a fraction of the patch's side;
  /// a hole's plate follows its rim out to (1 - falloff) of the room between its center and the
  /// patch's nearest border.
  double falloff = 0.15;
  /// On an open tube, a radius change and a wave fade in over this many local radii from the
  /// path's ends (straightening moves the whole tube).
  double end_band = 2.0;
  /// The scan's point spacing (data units; 0: unknown): an extent of the fitted template below it
  /// (a step's half-width on a sharp edge) is no measurement, and scaling it is refused.
  double resolution = 0;
};

/// The points of a scan moved by edits of a template fitted in a region (`fitted` with its
/// patch, as `fit_template` returns it). Within the patch, away from its fall-off bands, the edit
/// holds in full: the points refitted give the parameter scaled (tests/test_deform.cpp, "every
/// parameter"); the bands blend it into the scan beyond, which stays as it was, and so does a
/// point far off the template's surface (half the patch's smaller side: another surface of the
/// scan beside the feature's).
/// \throw InvalidArgument for an edit the template does not have (a wave of a bump, the radius
///   of a ridge, a factor that is not positive, a hole's chamfer, the depth of a hole in a sheet,
///   an extent below `DeformOptions::resolution`), or one that would fold the region over itself.
/// \throw Interrupted when a stop is asked.
std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                         const DeformOptions& options = {});

/// The points of a scan moved by edits of a tracked tube (`scale` of `radius_u`, `radius_v` or
/// `radius` (both), `wave`, `straighten`). A point belongs to the tube if it lies within about two local radii of the
/// path; where the path crosses itself, to the branch whose wall it fits best and, given
/// `normals` (one per point, zero where unknown: a mesh's vertex normals), faces most nearly.
/// Straightening a closed tube opens it at its seam (the track's first step).
/// A tracked ridge: `scale` of `height` or `half_width`, `wave` (sideways in its base)
/// and `straighten`, in the ridge's coordinates along its path (the file comment).
/// \throw InvalidArgument for a closed ridge track, a track of fewer than 2 steps, or a bad edit.
std::vector<Vec3> deform(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                         const DeformOptions& options = {}, const std::vector<Vec3>& normals = {});

} // namespace ffit
