// extend/: Algorithm 2 on generated tubes with known centerline and radius.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "ffit/extend/track.h"
#include "ffit/templates/shapes.h"

using namespace ffit;

namespace {

// Where p projects on the polyline `c` (closed: the last point joins the first): the distance
// and the arc length of the foot from c[0].
struct OnCurve {
  double distance = 0, arc = 0;
};
OnCurve project(const std::vector<Vec3>& c, bool closed, const Vec3& p) {
  OnCurve best{std::numeric_limits<double>::infinity(), 0};
  double arc = 0;
  const std::size_t segments = closed ? c.size() : c.size() - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const Vec3 a = c[i], b = c[(i + 1) % c.size()];
    const double len = (b - a).norm();
    const double t = std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0);
    const double d = (a + t * (b - a) - p).norm();
    if (d < best.distance) best = {d, arc + t * len};
    arc += len;
  }
  return best;
}

double polyline_length(const std::vector<Vec3>& c, bool closed) {
  double L = 0;
  for (std::size_t i = 0; i + 1 < c.size(); ++i) L += (c[i + 1] - c[i]).norm();
  return closed ? L + (c.front() - c.back()).norm() : L;
}

PointSetDistance scan_of(const std::vector<Vec3>& centerline, bool closed, double radius, std::size_t points, double noise, unsigned seed) {
  ScanOptions o;
  o.points = points, o.noise = noise, o.seed = seed, o.with_normals = false;
  const Geometry g = sample_surface(sweep_circle(centerline, std::vector<double>(centerline.size(), radius), closed, 48), o);
  return PointSetDistance(g.points);
}

} // namespace

TEST_CASE("tracking a helix tube from a point on its wall", "[extend][tube]") {
  const double r = 1.0;
  const std::vector<Vec3> c = helix_centerline(5, 6, 2, 800);
  const PointSetDistance data = scan_of(c, false, r, 30000, 0.01 * r, 11);
  const double L = polyline_length(c, false);
  // a point on the wall, half way along
  const Vec3 mid = c[400], tangent = (c[401] - c[399]).normalized();
  const Vec3 start = mid + r * any_perpendicular(tangent);
  for (Estimator e : {Estimator::linear, Estimator::bspline}) {
    TrackOptions o;
    o.estimator = e;
    const Track t = track_tube(data, start, o);
    double worst_center = 0, worst_radius = 0, iterations = 0;
    bool monotone = true;
    double previous = -1;
    for (const TrackStep& s : t.steps) {
      const OnCurve on = project(c, false, s.center);
      worst_center = std::max(worst_center, on.distance);
      worst_radius = std::max(worst_radius, std::abs(s.radius / r - 1));
      monotone = monotone && on.arc > previous;
      previous = on.arc;
      iterations += s.iterations;
    }
    const double covered = (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    std::printf("helix, %-7s: %zu steps, %.1f iterations a step, center within %.3f r, radius within %.2f%%, covers %.1f%%, %.0f ms; stopped: %s / %s\n",
                to_string(e).c_str(), t.steps.size(), iterations / static_cast<double>(t.steps.size()), worst_center / r,
                100 * worst_radius, 100 * covered, 1e3 * t.time_s, t.stopped_because.c_str(), t.stopped_back.c_str());
    CHECK(worst_center <= 0.05 * r);
    CHECK(worst_radius <= 0.03);
    CHECK(monotone);
    CHECK(covered >= 0.95);
    CHECK(t.stopped_because == "left_region");
    CHECK(t.stopped_back == "left_region");
    CHECK_FALSE(t.closed);
  }
}

TEST_CASE("tracking a figure-eight tube straight through the crossing where it meets itself", "[extend][tube][crossing]") {
  const double r = 1.0;
  const std::vector<Vec3> c = figure_eight_centerline(10, 0.5, 1200); // lobes 0.5 r apart at the crossing
  const PointSetDistance data = scan_of(c, true, r, 40000, 0.01 * r, 12);
  const double L = polyline_length(c, true);
  const Vec3 start = c[300] + Vec3(r, 0, 0); // on the wall at the far end of a lobe
  for (Estimator e : {Estimator::linear, Estimator::bspline}) {
    TrackOptions o;
    o.estimator = e;
    const Track t = track_tube(data, start, o);
    double worst_center = 0, worst_radius = 0, travelled = 0, iterations = 0;
    bool monotone = true;
    for (std::size_t i = 0; i < t.steps.size(); ++i) {
      const OnCurve on = project(c, true, t.steps[i].center);
      worst_center = std::max(worst_center, on.distance);
      worst_radius = std::max(worst_radius, std::abs(t.steps[i].radius / r - 1));
      iterations += t.steps[i].iterations;
      if (i > 0) {
        double advance = on.arc - project(c, true, t.steps[i - 1].center).arc;
        if (advance < -L / 2) advance += L; // across the curve's seam
        if (advance > L / 2) advance -= L;
        monotone = monotone && advance > 0 && advance < 3 * t.step; // no jump to the other branch
        travelled += advance;
      }
    }
    std::printf("figure eight, %-7s: %zu steps, %.1f iterations a step, center within %.3f r, radius within %.2f%%, covers %.1f%%, %.0f ms; stopped: %s\n",
                to_string(e).c_str(), t.steps.size(), iterations / static_cast<double>(t.steps.size()), worst_center / r,
                100 * worst_radius, 100 * (travelled + t.step) / L, 1e3 * t.time_s, t.stopped_because.c_str());
    CHECK(t.closed);
    CHECK(t.stopped_because == "closed_loop");
    CHECK(monotone);
    CHECK(worst_center <= 0.05 * r);
    CHECK(worst_radius <= 0.03);
    CHECK(travelled >= 0.95 * L - t.step);
  }
}

TEST_CASE("tracking a tube whose radius varies, and a noisy tube with 30% of its surface missing in patches", "[extend][tube]") {
  const std::vector<Vec3> c = helix_centerline(6, 8, 1.5, 900);
  const double L = polyline_length(c, false);
  SECTION("radius varying along the tube") {
    std::vector<double> radii;
    for (std::size_t i = 0; i < c.size(); ++i) radii.push_back(1.0 + 0.3 * std::sin(2 * M_PI * 2.0 * static_cast<double>(i) / c.size()));
    ScanOptions o;
    o.points = 40000, o.noise = 0.01, o.seed = 21, o.with_normals = false;
    const PointSetDistance data(sample_surface(sweep_circle(c, radii, false, 48), o).points);
    const Track t = track_tube(data, c[450] + radii[450] * any_perpendicular((c[451] - c[449]).normalized()));
    double worst_center = 0, worst_radius = 0;
    for (const TrackStep& s : t.steps) {
      // the truth at the nearest centerline sample
      std::size_t nearest = 0;
      for (std::size_t i = 1; i < c.size(); ++i)
        if ((c[i] - s.center).norm() < (c[nearest] - s.center).norm()) nearest = i;
      worst_center = std::max(worst_center, project(c, false, s.center).distance / radii[nearest]);
      worst_radius = std::max(worst_radius, std::abs(s.radius / radii[nearest] - 1));
    }
    const double covered = (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    std::printf("varying radius: %zu steps, center within %.3f r, radius within %.2f%%, covers %.1f%%; stopped: %s / %s\n", t.steps.size(),
                worst_center, 100 * worst_radius, 100 * covered, t.stopped_because.c_str(), t.stopped_back.c_str());
    CHECK(worst_center <= 0.05);
    CHECK(worst_radius <= 0.03);
    CHECK(covered >= 0.95);
  }
  SECTION("noise 3% of the radius, 30% missing in patches") {
    ScanOptions o;
    o.points = 40000, o.noise = 0.03, o.seed = 22, o.with_normals = false;
    // patches about a radius across
    o.missing = [](const Vec3& p) { return std::sin(2.6 * p.x() + 0.7) * std::sin(2.2 * p.y() + 0.3) * std::sin(1.8 * p.z() + 1.1) > 0.12; };
    const Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 48), o);
    const double missing = 1 - static_cast<double>(g.points.size()) / 40000;
    const PointSetDistance data(g.points);
    const Track t = track_tube(data, c[450] + any_perpendicular((c[451] - c[449]).normalized()));
    double worst_center = 0, worst_radius = 0;
    for (const TrackStep& s : t.steps) {
      worst_center = std::max(worst_center, project(c, false, s.center).distance);
      worst_radius = std::max(worst_radius, std::abs(s.radius - 1));
    }
    const double covered = (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    std::printf("30%% missing (%.0f%% dropped), noise 3%%: %zu steps, center within %.3f r, radius within %.2f%%, covers %.1f%%; stopped: %s / %s\n",
                100 * missing, t.steps.size(), worst_center, 100 * worst_radius, 100 * covered, t.stopped_because.c_str(), t.stopped_back.c_str());
    CHECK(missing > 0.25);
    CHECK(missing < 0.35);
    CHECK(worst_center <= 0.05);
    CHECK(worst_radius <= 0.03);
    CHECK(covered >= 0.95);
  }
}
