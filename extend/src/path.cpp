#include "ffit/extend/path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace {

// One row per quantity the spline carries: the instance's center, normal and intrinsics.
Eigen::VectorXd state_of(const TrackStep& s) {
  if (!s.instance) throw InvalidArgument("a track step without its instance has no path");
  const Eigen::VectorXd q = s.instance->parameters();
  Eigen::VectorXd state(6 + q.size() - 6);
  state << s.center, s.normal(), q.tail(q.size() - 6);
  return state;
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
  if (n < (track.closed ? 3u : 2u))
    throw InvalidArgument("a track's path needs at least " + std::to_string(track.closed ? 3 : 2) + " steps");
  if (per_step < 1) throw InvalidArgument("a track's path needs at least one sample a step");
  // A closed track is interpolated with three instances wrapped on either side, so that the
  // spline is smooth across the seam; its samples then run once around.
  const std::size_t wrap = track.closed ? std::min<std::size_t>(3, n) : 0;
  const auto columns = static_cast<Eigen::Index>(n + 2 * wrap + (track.closed ? 1 : 0));
  Eigen::MatrixXd P(state_of(track.steps[0]).size(), columns);
  for (Eigen::Index j = 0; j < columns; ++j) {
    const auto i = static_cast<std::ptrdiff_t>(j) - static_cast<std::ptrdiff_t>(wrap);
    const auto m = static_cast<std::ptrdiff_t>(n);
    P.col(j) = state_of(track.steps[static_cast<std::size_t>(((i % m) + m) % m)]);
    // a tube's normal is its section's axis, which has no sign: each the way of the one before
    if (j > 0 && !track.steps[0].instance->base_patch() && P.col(j).segment<3>(3).dot(P.col(j - 1).segment<3>(3)) < 0)
      P.col(j).segment<3>(3) *= -1;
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
    if ((k & 4095) == 0) throw_if_stop_requested();
    const Eigen::VectorXd q = spline.point(u0 + (u1 - u0) * static_cast<double>(k) / static_cast<double>(intervals));
    path.centers.push_back(q.head<3>());
    path.normals.push_back(q.segment<3>(3));
    path.intrinsics.push_back(q.tail(q.size() - 6));
  }
  // the width: the first extent among the intrinsics (TrackStep::width)
  const std::vector<ParameterSpec>& specs = track.steps[0].instance->kind().intrinsics();
  Eigen::Index width = 0;
  while (width + 1 < static_cast<Eigen::Index>(specs.size()) &&
         specs[static_cast<std::size_t>(width)].role != ParameterRole::extent)
    ++width;
  // an interpolating spline can overshoot between instances of very different widths: keep the
  // widths at least a tenth of the smallest instance's
  double smallest = std::numeric_limits<double>::infinity();
  for (const TrackStep& s : track.steps) smallest = std::min(smallest, s.width());
  for (Eigen::VectorXd& q : path.intrinsics) q[width] = std::max(q[width], 0.1 * smallest);
  for (const Eigen::VectorXd& q : path.intrinsics) path.radii.push_back(q[width]);
  path.update();
  for (std::size_t k = 0; k < path.normals.size(); ++k) {
    const Vec3 t = path.frames[k].tangent;
    path.normals[k] = (path.normals[k] - path.normals[k].dot(t) * t).normalized();
  }
  return path;
}

} // namespace ffit
