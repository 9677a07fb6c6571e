// A track reports only steps its data supports: from a start off a ridge's crest, beyond its foot,
// above it, at the data's edge, on a cylinder or in a sphere, a track either follows the true
// ridge or tube or is refused (no ridge fits at the start, no tube there: one step, stopped at
// the gate with a reason); never a phantom of the ridge's foot, a ridge flown off its data, a
// "ridge" across a cylinder or a tube inside a sphere.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "ffit/extend/track.h"
#include "ffit/kernel/error.h"
#include "support.h"

using namespace ffit;

namespace {

double phi(double t) { return std::abs(t) < 1 ? std::pow(1 - t * t, 3) : 0.0; }

// A ridge of height h and half-width w on a 12 x 12 plate, straight along x through the origin or
// on an arc of radius 10 about (0, -10); `noise` along z; 8,000 points. The crest's offset of a
// point (its y, or its distance to the arc) in `across`.
struct RidgeScan {
  std::vector<Point> points;
  bool arc = false;
  double h = 0.5, w = 1.5;
  double across(const Vec3& p) const { return arc ? std::hypot(p.x(), p.y() + 10) - 10 : p.y(); }
};

RidgeScan ridge_scan(bool arc, double h, double w, double noise, unsigned seed) {
  RidgeScan s;
  s.arc = arc, s.h = h, s.w = w;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-6, 6);
  std::normal_distribution<double> e(0, noise);
  for (int i = 0; i < 8000; ++i) {
    const double x = u(rng), y = u(rng);
    const double t = (arc ? std::hypot(x, y + 10) - 10 : y) / w;
    s.points.emplace_back(x, y, h * phi(t) + e(rng));
  }
  return s;
}

} // namespace

TEST_CASE("a ridge track follows the true ridge or is refused, from any start", "[extend][ridge][phantom]") {
  // straight and curved ridges of half-width 1 to 2 at noise 0.5% to 6% of their height; starts on
  // the crest, off it by a quarter to nine tenths of a half-width, beyond the foot by 1.2 to 3
  // half-widths, above the crest by half to twice its height, near the plate's edge
  std::mt19937 rng(20261224);
  std::uniform_real_distribution<double> u(0, 1);
  const double offsets[] = {0.0, 0.25, 0.5, 0.75, 0.9, 1.2, 1.5, 2.0, 3.0};
  const auto every = test::suite_every();
  int followed = 0, refused = 0, cases = 0;
  for (int k = 0; k < 36; ++k) {
    const bool arc = k % 2 == 1;
    const double w = 1 + u(rng), h = 0.5, noise = h * std::pow(10.0, -2.3 + 1.1 * u(rng));
    const int kind = k % 12 < 9 ? 0 : k % 12 < 11 ? 1 : 2; // off the crest, above it, at the edge
    const double off = offsets[static_cast<std::size_t>(k) % 9] * w * (u(rng) < 0.5 ? -1 : 1), x0 = 4 * (u(rng) - 0.5);
    const unsigned seed = static_cast<unsigned>(rng());
    if (static_cast<std::size_t>(k) % every != 0) continue;
    const RidgeScan scan = ridge_scan(arc, h, w, noise, seed);
    // the start: across the crest at x0 by `off` (on an arc: along its radius), on the surface
    Vec3 start;
    if (kind == 2)
      start = Vec3(x0, 5.7, 0);
    else {
      const Vec3 dir = arc ? Vec3(x0, 10, 0).normalized() : Vec3(0, 1, 0);
      const Vec3 crest = arc ? Vec3(x0, -10, 0) + 10 * dir : Vec3(x0, 0, 0);
      start = crest + off * dir;
      start.z() = h * phi(off / w) + (kind == 1 ? (0.5 + 1.5 * u(rng)) * h : 0.0);
    }
    INFO("ridge " << k << (arc ? " (arc)" : " (straight)") << ": half-width " << w << ", noise " << noise << ", start "
                  << start.transpose());
    ++cases;
    try {
      const Track t = track_ridge(PointSetDistance(scan.points), start);
      if (t.steps.size() < 2) {
        ++refused;
        CHECK(!t.stop_detail.empty());
        CHECK(!(kind == 0 && std::abs(off) <= 0.5 * w)); // (as below: a start near the crest is followed)
        continue;
      }
      // every step on the true ridge: its crest within a tenth of a half-width, its size within 5%
      for (const TrackStep& s : t.steps) {
        INFO("step " << s.index << " at " << s.center.transpose() << ": height " << s.value("height") << ", half-width "
                     << s.width());
        CHECK(std::abs(scan.across(s.center)) < 0.1 * w);
        CHECK(std::abs(std::abs(s.value("height")) / h - 1) < 0.05);
        CHECK(std::abs(s.width() / w - 1) < 0.05);
      }
      ++followed;
    } catch (const InvalidInput& e) {
      ++refused;
      CHECK(std::string(e.what()).find("no ridge fits the data near the start point") != std::string::npos);
      // (a start on the crest or within half a half-width of it is no start to refuse)
      CHECK(!(kind == 0 && std::abs(off) <= 0.5 * w));
    }
  }
  std::printf("\nridge starts: %d followed the ridge, %d refused, of %d\n", followed, refused, cases);
  CHECK(followed > 0);
}

TEST_CASE("a ridge asked of a cylinder, a tube asked of a sphere: refused, not phantoms", "[extend][phantom]") {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> e(0, 0.01);
  for (double radius : {2.0, 4.0}) {
    std::vector<Point> cylinder, sphere;
    for (int i = 0; i < 6000; ++i) {
      const double t = 2 * M_PI * u(rng), z = 12 * u(rng) - 6, r = radius + e(rng);
      cylinder.emplace_back(z, r * std::cos(t), r * std::sin(t));
      Vec3 v(e(rng), e(rng), e(rng));
      while (v.norm() < 1e-6) v = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
      sphere.push_back(to_point((radius + e(rng)) * v.normalized()));
    }
    INFO("radius " << radius);
    for (const Vec3& start : {Vec3(0, radius, 0), Vec3(3, radius / std::sqrt(2.0), radius / std::sqrt(2.0))})
      CHECK_THROWS_AS(track_ridge(PointSetDistance(cylinder), start), InvalidInput);
    // a tube from the sphere's middle: one step, stopped at the gate, saying why
    const Track t = track_tube(PointSetDistance(sphere), Vec3::Zero());
    CHECK(t.steps.size() == 1);
    CHECK(t.stopped_because == TrackStop::gate);
    CHECK(t.stop_detail.find("lie on its wall") != std::string::npos);
    // the cylinder is a tube (steps of 0.8 radii along its 12)
    const Track c = track_tube(PointSetDistance(cylinder), Vec3::Zero());
    CHECK(c.steps.size() >= 3);
    CHECK(c.length > 12 - 3 * radius);
    for (const TrackStep& s : c.steps) CHECK(s.value("radius") == Approx(radius).epsilon(0.03));
  }
}
