/// \file
/// Two geometries compared as `ffit distance` compares them: both directions of M(A, B), the
/// symmetric Hausdorff distance and A's sigma against B, measured in a frame of both (no square
/// overflows or underflows at 1e200 or 1e-200) with the numbers in the data's units.
#pragma once

#include <cstddef>
#include <string>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"

namespace ffit {

/// Options of `compare`.
struct CompareOptions {
  /// The faces' sampling for the Hausdorff distance (data units; 0: `default_hausdorff_spacing`).
  double hausdorff_spacing = 0;
  /// The most samples a direction takes; the spacing grows to fit (`HausdorffSampling`).
  std::size_t hausdorff_samples = hausdorff_sample_budget;
  Engine engine = Engine::cgal; ///< the distance queries' engine (engine.h)
};

/// What `compare` measured (data units).
struct Comparison {
  double mdhd_ab = 0;                     ///< M(A, B)
  double mdhd_ba = 0;                     ///< M(B, A)
  double hausdorff = 0;                   ///< max(h(A, B), h(B, A)), exact up to `hausdorff_spacing`
  double sigma_ab = 0;                    ///< sigma of A's points against B (0 for fewer than two points)
  double hausdorff_spacing = 0;           ///< achieved: the true Hausdorff distance lies within it above
  double hausdorff_spacing_requested = 0; ///< what was asked (or the default)
  std::size_t hausdorff_samples = 0;      ///< samples taken in both directions
};

/// A and B compared in a frame of both. A mesh none of whose faces has an area is measured as
/// the point set of its vertices. \throw InvalidInput naming `a_name` or `b_name` for a point
/// farther than `far_point_limit` typical distances from the others (frame.h), or an empty one.
/// \throw InvalidArgument for a negative spacing or a budget below 1,000.
/// \throw Interrupted when a stop is asked.
Comparison compare(const Geometry& A, const Geometry& B, const CompareOptions& options = {},
                   const std::string& a_name = "A", const std::string& b_name = "B");

} // namespace ffit
