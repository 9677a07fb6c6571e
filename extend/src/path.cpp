#include "ffit/extend/path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/error.h"

namespace ffit {
namespace {

// One row per quantity the spline carries: a tube's center and radius, a ridge's center,
// normal, height and half-width.
Eigen::VectorXd state_of(TemplateType type, const TrackStep& s) {
  Eigen::VectorXd q(type == TemplateType::ridge ? 8 : 4);
  if (type == TemplateType::ridge)
    q << s.center, s.normal, s.height, s.half_width;
  else
    q << s.center, s.radius;
  return q;
}

} // namespace

double TrackPath::length() const {
  if (centers.size() < 2) return 0;
  return arc.back() + (closed ? (centers.front() - centers.back()).norm() : 0.0);
}

void TrackPath::update(const Vec3* first_normal) {
  frames = rotation_minimizing_frames(centers, closed);
  if (first_normal) {
    // turn every frame about its tangent by the angle that brings the first one to first_normal
    const CurveFrame& f0 = frames.front();
    const Vec3 want = *first_normal - first_normal->dot(f0.tangent) * f0.tangent;
    if (want.norm() > 1e-12) {
      const double a = std::atan2(want.dot(f0.binormal), want.dot(f0.normal));
      for (CurveFrame& f : frames) {
        const Vec3 n = std::cos(a) * f.normal + std::sin(a) * f.binormal;
        f.normal = n;
        f.binormal = f.tangent.cross(n);
      }
    }
  }
  arc.assign(centers.size(), 0.0);
  for (std::size_t i = 1; i < centers.size(); ++i) arc[i] = arc[i - 1] + (centers[i] - centers[i - 1]).norm();
}

TrackPath track_path(const Track& track, int per_step) {
  const std::size_t n = track.steps.size();
  if (n < (track.closed ? 3u : 2u)) throw InvalidArgument("a track's path needs at least " + std::to_string(track.closed ? 3 : 2) + " steps");
  if (per_step < 1) throw InvalidArgument("a track's path needs at least one sample a step");
  // A closed track is interpolated with three instances wrapped on either side, so that the
  // spline is smooth across the seam; its samples then run once around.
  const std::size_t wrap = track.closed ? std::min<std::size_t>(3, n) : 0;
  const auto columns = static_cast<Eigen::Index>(n + 2 * wrap + (track.closed ? 1 : 0));
  Eigen::MatrixXd P(state_of(track.type, track.steps[0]).size(), columns);
  for (Eigen::Index j = 0; j < columns; ++j) {
    const auto i = static_cast<std::ptrdiff_t>(j) - static_cast<std::ptrdiff_t>(wrap);
    const auto m = static_cast<std::ptrdiff_t>(n);
    P.col(j) = state_of(track.type, track.steps[static_cast<std::size_t>(((i % m) + m) % m)]);
  }
  const BSplineCurve spline(P, 3);
  const double u0 = spline.parameters()[static_cast<Eigen::Index>(wrap)];
  const double u1 = spline.parameters()[static_cast<Eigen::Index>(wrap + n - (track.closed ? 0 : 1))];
  const std::size_t count = static_cast<std::size_t>(per_step) * (track.closed ? n : n - 1) + (track.closed ? 0 : 1);
  const std::size_t intervals = track.closed ? count : count - 1;
  TrackPath path;
  path.type = track.type;
  path.closed = track.closed;
  for (std::size_t k = 0; k < count; ++k) {
    const Eigen::VectorXd q = spline.point(u0 + (u1 - u0) * static_cast<double>(k) / static_cast<double>(intervals));
    path.centers.push_back(q.head<3>());
    if (track.type == TemplateType::ridge) {
      path.normals.push_back(q.segment<3>(3));
      path.heights.push_back(q[6]);
      path.radii.push_back(q[7]);
    } else {
      path.radii.push_back(q[3]);
    }
  }
  // an interpolating spline can overshoot between instances of very different widths: keep the
  // widths at least a tenth of the smallest instance's
  double smallest = std::numeric_limits<double>::infinity();
  for (const TrackStep& s : track.steps) smallest = std::min(smallest, track.type == TemplateType::ridge ? s.half_width : s.radius);
  for (double& r : path.radii) r = std::max(r, 0.1 * smallest);
  path.update();
  for (std::size_t k = 0; k < path.normals.size(); ++k) {
    const Vec3 t = path.frames[k].tangent;
    path.normals[k] = (path.normals[k] - path.normals[k].dot(t) * t).normalized();
  }
  return path;
}

} // namespace ffit
