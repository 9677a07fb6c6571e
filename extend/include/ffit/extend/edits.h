/// \file
/// What edits of a fitted template and of a track share (`deform`, deform.h): the factors of
/// `--scale` edits by parameter, a sampled path with its arc length, and the checks of a wave.
/// The extendable kinds' track edits (extendable.h) are written with them.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "ffit/distance/distance.h"
#include "ffit/extend/deform.h"
#include "ffit/templates/kind.h"

namespace ffit::edits {

/// The factor of every intrinsic parameter of a kind: the product of the edits' factors on it, by
/// its own name or an alias of the kind (a bump's "radius" scales both radii).
/// \throw InvalidEdit for an edit of a name the kind does not have (naming the ones it has), a
///   factor that is not a positive number, or an edit that is not a scale.
std::map<std::string, double> scale_factors(const std::vector<Edit>& edits, const TemplateKind& kind);

/// A wave's amplitude and wavelength checked. \throw InvalidEdit unless its wavelength is positive
/// and its amplitude finite.
void check_wave(const Edit& edit);

/// A sampled path: its samples and their arc length from the first; segment i joins samples i and
/// i + 1.
struct Polyline {
  std::vector<Vec3> c;     ///< the samples
  std::vector<double> arc; ///< the arc length of each from the first

  /// The number of segments.
  std::size_t segments() const { return c.size() - 1; }
  /// The path's length.
  double length() const { return arc.back(); }
  /// `arc` from the samples.
  void update_arc() {
    arc.assign(c.size(), 0.0);
    for (std::size_t i = 1; i < c.size(); ++i) arc[i] = arc[i - 1] + (c[i] - c[i - 1]).norm();
  }
  /// A quantity of the samples at fraction f of segment i.
  static double at(const std::vector<double>& v, std::size_t i, double f) { return (1 - f) * v[i] + f * v[i + 1]; }
  /// The weight of an edit at each sample of an open path: rising from 0 at either end over
  /// `band` of the local widths `w` (smoothstep), 1 beyond.
  std::vector<double> end_weights(const std::vector<double>& w, double band) const;
};

/// A search structure of a path's samples, to find the segments near a point.
PointSetDistance samples_of(const std::vector<Vec3>& c);

} // namespace ffit::edits
