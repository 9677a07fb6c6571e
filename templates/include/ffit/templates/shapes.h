/// \file
/// Generated scans with known ground truth: a template sampled by area, with seeded noise,
/// outliers and missing parts. They serve the tests, the benchmarks and the bundled samples.
#pragma once

#include <functional>

#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// Options of `sample_surface`.
struct ScanOptions {
  std::size_t points = 5000;   ///< samples drawn by area over the surface
  double noise = 0;            ///< standard deviation of Gaussian noise along the face normal (data units)
  double outlier_fraction = 0; ///< extra points, uniform in the bounding box grown by 5% per side, as a fraction of `points`
  /// Points for which this returns true are dropped (a missing part). Empty: nothing dropped.
  std::function<bool(const Vec3&)> missing;
  unsigned seed = 1;           ///< random seed (runs with the same seed give the same scan)
  bool with_normals = true;    ///< give each sample its face's normal (outliers get none: zero)
};

/// Samples a triangle mesh by area into a point set.
Geometry sample_surface(const Mesh& mesh, const ScanOptions& options);

/// A scan of a template: `T^I` digitized at `density` and sampled by area.
Geometry sample_template(const FeatureTemplate& tmpl, const ScanOptions& options, int density = 60);

} // namespace ffit
