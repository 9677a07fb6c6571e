/// \file
/// Samples of a surface taken unevenly: the parts of a scan sampled far more densely than the
/// rest (a patch scanned again and again, a pile of points on one spot) found from the points'
/// k-th neighbour distances and thinned to about three times the density of the rest, so that
/// they neither set a scan's typical spacing nor outweigh the rest of its surface.
#pragma once

#include <cstddef>
#include <vector>

#include "ffit/kernel/large_buffer.h"
#include "ffit/kernel/types.h"

namespace ffit {

/// A part of a scan is dense where its points' k-th neighbour lies closer than this share of the
/// surface's typical k-th distance (`surface_kth`): nine times the density of the rest or more.
constexpr double dense_share_of_kth = 1.0 / 3;
/// The share of a scan's points a dense part must hold to be thinned (`thin_dense_parts`): a
/// denser patch with fewer points is detail, not a pile that outweighs the rest.
constexpr double thinned_share = 0.1;

/// How a scan samples its surface, from a sample of its points.
struct SurfaceSampling {
  double kth = 0;           ///< the surface's typical k-th neighbour distance
  bool dense_parts = false; ///< the sample shows a part sampled nine times as densely as the rest or more
};

/// How a scan samples its surface, from a sample of its points (`points`) and each one's k-th
/// neighbour distance among all of the scan's (`kth`, in the same order). The typical k-th
/// distance is their median; but where most points sit in a part sampled far more densely than
/// the rest (the median below a third of the 90th percentile), and that part is compact (the
/// sparser points' distance to the nearest dense one, in the median, above five times their own
/// k-th distance: stray points about a surface lie near it, the rest of a surface beside a
/// re-scanned patch lies far from it), it is the sparser points' median, where they are a tenth
/// of the sample or more. `dense_parts` says whether a dense part is worth `thin_dense_parts`'
/// count (so, or a tenth of the sample below a third of the median).
SurfaceSampling surface_sampling(const std::vector<Vec3>& points, const std::vector<double>& kth);

/// The points kept when the dense parts of a scan are thinned: `points` with each one's k-th
/// neighbour distance (`kth`) and the surface's typical one (`typical`, `surface_sampling`). Where the
/// dense points (`kth < typical / 3`) are more than a tenth of all, each of them is kept with the
/// chance `3 (kth / typical)^2`, which brings a dense part to about three times the density of
/// the rest (by a hash of its index: the same points every run; a random share keeps the noise's
/// spread across the surface, which one point a cell would flatten), and at least the first in
/// each cube `typical` wide (a pile of copies of one point keeps one); every other point is kept.
/// Returns the indices kept, in order; empty where nothing is thinned.
std::vector<std::size_t> thin_dense_parts(const std::vector<Vec3>& points, const LargeVector<double>& kth,
                                          double typical);

} // namespace ffit
