// Which points a fit explains, and every point's distance to a fitted template: what a caller
// asks of a fit besides its parameters (Efficient RANSAC's assigned points, a heat map).
#include <algorithm>
#include <cmath>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/parallel.h"

namespace ffit {

std::vector<char> explained_points(const std::vector<Vec3>& points, const FitResult& fit, bool on_feature) {
  std::vector<char> out(points.size(), 0);
  if (!fit.fitted || points.empty()) return out;
  // in a frame of the points where their squares could overflow or underflow (frame.h)
  const Frame frame = working_frame(points);
  const bool identity = frame.identity();
  std::vector<Vec3> local_points;
  if (!identity)
    for (const Vec3& p : points) local_points.push_back(frame.to_local(p));
  const std::vector<Vec3>& at = identity ? points : local_points;
  const std::unique_ptr<FeatureTemplate> local = identity ? nullptr : to_frame(*fit.fitted, frame.offset, frame.scale);
  const FeatureTemplate& t = identity ? *fit.fitted : *local;
  Eigen::VectorXd d;
  t.surface_distances(at, d, nullptr);
  const double band = 3 * fit.score.noise / frame.scale;
  const TemplateKind& kind = t.kind();
  for (std::size_t i = 0; i < points.size(); ++i)
    out[i] = std::abs(d[static_cast<Eigen::Index>(i)]) <= band && (!on_feature || kind.supports(t, at[i]));
  return out;
}

std::vector<double> distances_to_template(const std::vector<Vec3>& points, const FeatureTemplate& t, int density,
                                          Engine engine) {
  if (points.empty()) return {};
  // in a frame of the points where their squares could overflow or underflow (frame.h)
  const Frame frame = working_frame(points);
  const std::unique_ptr<FeatureTemplate> local = to_frame(t, frame.offset, frame.scale);
  const std::unique_ptr<DistanceField> field = mesh_distance(to_geometry(local->digitize(density).inner), engine);
  std::vector<double> out(points.size());
  parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out[i] = field->distance(frame.to_local(points[i])) * frame.scale;
  });
  return out;
}

} // namespace ffit
