// extend/: the extendable hole's section. Generated tubes of elliptic sections (aspects
// 1.2 to 2.5, sections turning along the path, noise 0.02% to 3% of the major semi-axis, strays,
// missing patches) and lofts (a circle that flattens, a radius that halves), each tracked from one
// point on its wall and checked against its known centerline and sections. FFIT_DEBUG_SECTIONS=1
// prints every step against its truth; FFIT_SECTIONS_CASE=N runs only case N of the elliptic suite.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "ffit/distance/distance.h"
#include "ffit/extend/path.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/templates/shapes.h"
#include "support.h"

using namespace ffit;

namespace {

// A tube's truth: its centerline samples, their sections (semi-axes a >= b, the major axis at
// `angle` from the rotation-minimizing frame's normal towards its binormal) and frames.
struct TubeTruth {
  std::vector<Vec3> c;
  std::vector<double> a, b, angle;
  std::vector<CurveFrame> frames;
  std::vector<double> arc;

  Vec3 major(std::size_t i) const {
    return std::cos(angle[i]) * frames[i].normal + std::sin(angle[i]) * frames[i].binormal;
  }
  double length() const { return arc.back(); }
  void finish() {
    frames = rotation_minimizing_frames(c, false);
    arc.assign(c.size(), 0.0);
    for (std::size_t i = 1; i < c.size(); ++i) arc[i] = arc[i - 1] + (c[i] - c[i - 1]).norm();
  }
  // The nearest point of the centerline: its distance, its arc length and the sample before it.
  struct Foot {
    double distance = 0, arc = 0;
    std::size_t i = 0;
  };
  Foot foot(const Vec3& p) const {
    Foot best{std::numeric_limits<double>::infinity(), 0, 0};
    for (std::size_t i = 0; i + 1 < c.size(); ++i) {
      const Vec3 d = c[i + 1] - c[i];
      const double t = std::clamp((p - c[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      const double dist = (c[i] + t * d - p).norm();
      if (dist < best.distance) best = {dist, arc[i] + t * d.norm(), t < 0.5 ? i : i + 1};
    }
    return best;
  }
};

// How a track matches its truth: the worst center (over the local minor semi-axis), the worst
// semi-axes (relative), the worst section axis (degrees, where the section is elliptic by 10% or
// more), and the share of the centerline covered.
struct SectionErrors {
  double center = 0, a = 0, b = 0, axis_deg = 0, covered = 0;
  std::size_t steps = 0;
};
SectionErrors compare(const Track& t, const TubeTruth& truth) {
  SectionErrors e;
  e.steps = t.steps.size();
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const TrackStep& s : t.steps) {
    const TubeTruth::Foot f = truth.foot(s.center);
    lo = std::min(lo, f.arc), hi = std::max(hi, f.arc);
    const std::size_t i = f.i;
    if (std::getenv("FFIT_DEBUG_SECTIONS"))
      std::printf(
          "  step %d arc %.2f: center off %.3f, axis off %.1f deg, a %.4f (%.4f), b %.4f (%.4f), objective %.4g, "
          "iterations %d, points %zu\n",
          s.index, f.arc, f.distance,
          std::acos(std::min(1.0, std::abs(s.axis.dot(truth.frames[i].tangent)))) * 180 / M_PI, s.value("radius_u"),
          truth.a[i], s.value("radius_v"), truth.b[i], s.objective, s.iterations, s.points);
    e.center = std::max(e.center, f.distance / truth.b[i]);
    e.a = std::max(e.a, std::abs(s.value("radius_u") / truth.a[i] - 1));
    e.b = std::max(e.b, std::abs(s.value("radius_v") / truth.b[i] - 1));
    if (truth.a[i] >= 1.1 * truth.b[i]) {
      const Vec3 m = truth.major(i);
      const Vec3 fitted = s.normal() - s.normal().dot(truth.frames[i].tangent) * truth.frames[i].tangent;
      e.axis_deg = std::max(e.axis_deg, std::acos(std::min(1.0, std::abs(fitted.normalized().dot(m)))) * 180 / M_PI);
    }
  }
  e.covered = (hi - lo) / truth.length();
  return e;
}

PointSetDistance scan_of(const TubeTruth& truth, std::size_t points, double noise, double strays, bool holes,
                         unsigned seed) {
  ScanOptions o;
  o.points = points, o.noise = noise, o.seed = seed, o.with_normals = false, o.outlier_fraction = strays;
  // missing patches: balls of one major semi-axis about every 7th unit of the path, on one side
  if (holes)
    o.missing = [&truth](const Vec3& p) {
      const TubeTruth::Foot f = truth.foot(p);
      const double phase = std::fmod(f.arc, 7.0);
      return phase > 3 && phase < 4.5 && (p - truth.c[f.i]).dot(truth.frames[f.i].normal) > 0;
    };
  return PointSetDistance(sample_surface(sweep_ellipse(truth.c, truth.a, truth.b, truth.angle, false, 64), o).points);
}

// A start on the wall at the middle of the tube, on its major axis.
Vec3 wall_start(const TubeTruth& truth) {
  const std::size_t m = truth.c.size() / 2;
  return truth.c[m] + truth.a[m] * truth.major(m);
}

} // namespace

TEST_CASE("tracking tubes of elliptic sections: semi-axes and the turning section axis", "[extend][section]") {
  // a gentle helix (curvature radius about 9 major semi-axes), a = 1
  const std::vector<Vec3> path = helix_centerline(8, 12, 1.1, 700);
  std::size_t count = 0, cases = 0;
  for (const double aspect : {1.2, 1.6, 2.5})
    for (const double twist : {0.0, 0.05}) // the section's turn per unit of path, radians
      for (const double noise : {0.0002, 0.01, 0.03}) {
        if (count++ % test::suite_every()) continue;
        if (const char* only = std::getenv("FFIT_SECTIONS_CASE");
            only && std::atoi(only) != static_cast<int>(count - 1))
          continue;
        ++cases;
        TubeTruth truth;
        truth.c = path;
        truth.finish();
        for (std::size_t i = 0; i < path.size(); ++i)
          truth.a.push_back(1.0), truth.b.push_back(1.0 / aspect), truth.angle.push_back(0.3 + twist * truth.arc[i]);
        // the noisiest also with 3% strays and missing patches
        const bool rough = noise == 0.03;
        const PointSetDistance data =
            scan_of(truth, 40000, noise, rough ? 0.03 : 0.0, rough, 300 + static_cast<unsigned>(count));
        const Track t = track_tube(data, wall_start(truth));
        const SectionErrors e = compare(t, truth);
        std::printf(
            "elliptic tube aspect %.1f, twist %.2f, noise %.2f%%%s: %zu steps, center within %.3f b, a within %.2f%%, "
            "b within %.2f%%, "
            "axis within %.1f deg, covers %.1f%%; stopped: %s / %s\n",
            aspect, twist, 100 * noise, rough ? " (3% strays, patches missing)" : "", e.steps, e.center, 100 * e.a,
            100 * e.b, e.axis_deg, 100 * e.covered, to_string(t.stopped_because).c_str(),
            to_string(t.stopped_back).c_str());
        CHECK(e.center <= 0.05);
        CHECK(e.a <= 0.03);
        CHECK(e.b <= 0.03);
        CHECK(e.axis_deg <= (aspect < 1.5 ? 6.0 : 3.0));
        CHECK(e.covered >= 0.9);
      }
  CHECK(cases > 0);
}

TEST_CASE("a round tube's section stays round, its axis carried without spin", "[extend][section]") {
  TubeTruth truth;
  truth.c = helix_centerline(8, 12, 1.1, 700);
  truth.finish();
  for (std::size_t i = 0; i < truth.c.size(); ++i)
    truth.a.push_back(1.0), truth.b.push_back(1.0), truth.angle.push_back(0.0);
  const Track t = track_tube(scan_of(truth, 40000, 0.01, 0.0, false, 31), wall_start(truth));
  std::size_t round = 0;
  double turn = 0; // the largest turn of the section axis about the path between consecutive steps
  for (std::size_t i = 0; i < t.steps.size(); ++i) {
    round += t.steps[i].value("radius_u") == t.steps[i].value("radius_v");
    if (i == 0) continue;
    const Vec3 a = t.steps[i - 1].normal(), b = t.steps[i].normal(), u = t.steps[i].axis;
    turn = std::max(turn, std::abs(std::atan2(a.cross(b).dot(u), a.dot(b))) * 180 / M_PI);
  }
  const SectionErrors e = compare(t, truth);
  std::printf("round tube: %zu steps, %zu round, section axis turns at most %.2f deg a step, radius within %.2f%%\n",
              t.steps.size(), round, turn, 100 * std::max(e.a, e.b));
  CHECK(round >= t.steps.size() * 95 / 100);
  CHECK(turn < 3);
  CHECK(e.a <= 0.01);
  CHECK(e.covered >= 0.9);
}

TEST_CASE("tracking lofts: a circle that flattens, a radius that halves", "[extend][section]") {
  // an arc of radius 20, 40 long
  std::vector<Vec3> c;
  for (int i = 0; i <= 600; ++i) {
    const double s = 40.0 * i / 600, phi = s / 20;
    c.emplace_back(20 * std::sin(phi), 20 * (1 - std::cos(phi)), 0.1 * s);
  }
  struct Loft {
    const char* name;
    std::function<double(double)> a, b; // of the fraction along
  };
  const std::vector<Loft> lofts{
      {"circle to an ellipse of aspect 2", [](double) { return 1.0; }, [](double f) { return 1.0 - 0.5 * f; }},
      {"radius halving", [](double f) { return 1.0 - 0.5 * f; }, [](double f) { return 1.0 - 0.5 * f; }},
      {"ellipse to circle, halving", [](double f) { return 1.2 - 0.7 * f; }, [](double f) { return 0.6 - 0.1 * f; }}};
  std::size_t count = 0;
  for (const Loft& loft : lofts)
    for (const double noise : {0.002, 0.02}) {
      if (count++ % test::suite_every()) continue;
      TubeTruth truth;
      truth.c = c;
      truth.finish();
      for (std::size_t i = 0; i < c.size(); ++i) {
        const double f = truth.arc[i] / truth.arc.back();
        truth.a.push_back(loft.a(f)), truth.b.push_back(loft.b(f)), truth.angle.push_back(0.7);
      }
      const Track t =
          track_tube(scan_of(truth, 40000, noise, 0.0, false, 50 + static_cast<unsigned>(count)), wall_start(truth));
      const SectionErrors e = compare(t, truth);
      std::printf(
          "loft, %s, noise %.1f%%: %zu steps, center within %.3f b, a within %.2f%%, b within %.2f%%, axis within %.1f "
          "deg, covers %.1f%%; "
          "stopped: %s / %s\n",
          loft.name, 100 * noise, e.steps, e.center, 100 * e.a, 100 * e.b, e.axis_deg, 100 * e.covered,
          to_string(t.stopped_because).c_str(), to_string(t.stopped_back).c_str());
      CHECK(e.center <= 0.05);
      CHECK(e.a <= 0.03);
      CHECK(e.b <= 0.03);
      CHECK(e.covered >= 0.9);
      // the step follows the local radius, 0.8 of it (the one of the step it was taken from: the
      // one before on the way ahead, the one after on the way back)
      std::size_t off = 0;
      for (std::size_t i = 1; i < t.steps.size(); ++i) {
        const double step = (t.steps[i].center - t.steps[i - 1].center).norm();
        const double r0 = t.steps[i - 1].local_radius(), r1 = t.steps[i].local_radius();
        off += !(step > 0.95 * 0.8 * std::min(r0, r1) && step < 1.05 * 0.8 * std::max(r0, r1));
      }
      CHECK(off == 0);
    }
}
