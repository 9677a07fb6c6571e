#include "ffit/kernel/frame.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "ffit/kernel/error.h"

namespace ffit {
namespace {

template <class P>
Frame frame_of(const std::vector<P>& points, Vec3 (*get)(const P&)) {
  Frame f;
  if (points.empty()) return f;
  std::vector<double> c(points.size());
  for (int k = 0; k < 3; ++k) {
    for (std::size_t i = 0; i < points.size(); ++i) c[i] = get(points[i])[k];
    std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
    f.offset[k] = c[c.size() / 2];
  }
  for (std::size_t i = 0; i < points.size(); ++i) c[i] = safe_distance(get(points[i]), f.offset);
  std::nth_element(c.begin(), c.begin() + static_cast<std::ptrdiff_t>(c.size() / 2), c.end());
  f.scale = c[c.size() / 2];
  if (!(f.scale > 0)) { // more than half the points on the median: the largest finite distance
    double most = 0;
    for (double d : c)
      if (std::isfinite(d)) most = std::max(most, d);
    f.scale = most;
  }
  return f;
}

Vec3 of_point(const Point& p) { return to_eigen(p); }
Vec3 of_vec(const Vec3& v) { return v; }

} // namespace

double safe_distance(const Vec3& a, const Vec3& b) {
  const Vec3 d = a - b;
  const double m = d.cwiseAbs().maxCoeff();
  if (!(m > 0) || !std::isfinite(m)) return m;
  return m * (d / m).norm();
}

Frame robust_frame(const std::vector<Point>& points) { return frame_of<Point>(points, of_point); }
Frame robust_frame(const std::vector<Vec3>& points) { return frame_of<Vec3>(points, of_vec); }

namespace {

template <class P>
Frame working_frame_of(const std::vector<P>& points, Vec3 (*get)(const P&)) {
  const Frame frame = frame_of<P>(points, get);
  double largest = 0;
  for (const P& p : points) largest = std::max(largest, get(p).cwiseAbs().maxCoeff());
  const bool moderate = largest < 1e100 && (!(frame.scale > 0) || frame.scale > 1e-100);
  return moderate || !(frame.scale > 0) ? Frame{} : frame;
}

} // namespace

Frame working_frame(const std::vector<Point>& points) { return working_frame_of<Point>(points, of_point); }
Frame working_frame(const std::vector<Vec3>& points) { return working_frame_of<Vec3>(points, of_vec); }

Geometry in_frame(Geometry g, const Frame& frame) {
  for (Point& p : g.points) p = to_point(frame.to_local(to_eigen(p)));
  return g;
}

void check_far_points(const std::vector<Point>& points, const Frame& frame, const std::string& source) {
  if (!(frame.scale > 0)) return;
  const double limit = far_point_limit * frame.scale;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double d = safe_distance(to_eigen(points[i]), frame.offset);
    if (d > limit) {
      char text[200];
      std::snprintf(text, sizeof text,
                    "point %zu (%g, %g, %g) lies %.2g times the points' typical distance from their middle", i,
                    points[i].x(), points[i].y(), points[i].z(), d / frame.scale);
      throw InvalidInput(
          source, std::string(text) +
                      ": a placeholder or a glitch, not a measurement (remove it, or leave it out of the region)");
    }
  }
}

} // namespace ffit
