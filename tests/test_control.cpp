// The library as an application calls it: per-call control (ffit/kernel/control.h: a
// callback that sees a call's progress and stops it, a thread limit of the call's own), the
// options' ranges checked by the library, in-memory input checked as files are, and the reports
// written and read back by the library (ffit/extend/report.h).
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "ffit/extend/report.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/shapes.h"

using namespace ffit;

namespace {

// A tilted bump scan (noise 0.05 on a 12 x 12 patch).
Geometry bump_scan(std::size_t points, unsigned seed) {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3(0.3, -0.2, 0.1), Vec3(0.1, 0.2, 1).normalized(), Vec3(1, 0.3, 0));
  p.height = 1.2, p.radius_u = 2.5, p.radius_v = 1.6;
  Patch patch;
  patch.length_x = patch.length_y = 12;
  ScanOptions so;
  so.points = points, so.noise = 0.05, so.seed = seed, so.with_normals = false;
  return sample_template(BumpTemplate(p, patch), so, 60);
}

} // namespace

TEST_CASE("a call's callback sees its progress from 0 to 1 and stops that call alone", "[control]") {
  const Region region = prepare_region(bump_scan(4000, 3));
  RecognizeOptions plain;
  const Recognition reference = recognize(region, plain);
  REQUIRE(reference.type == TemplateType::bump);

  SECTION("the progress rises from 0 to 1, and the answer is the call's without a callback") {
    std::vector<double> seen;
    RecognizeOptions o;
    o.fit.control.callback = [&](double f) {
      seen.push_back(f);
      return true;
    };
    const Recognition r = recognize(region, o);
    REQUIRE(seen.size() >= 3);
    CHECK(seen.front() == 0);
    CHECK(seen.back() == 1);
    for (std::size_t i = 1; i < seen.size(); ++i) CHECK(seen[i] >= seen[i - 1]);
    CHECK(r.type == reference.type);
    for (std::size_t k = 0; k < r.candidates.size(); ++k)
      CHECK(r.candidates[k].fitted->parameters() == reference.candidates[k].fitted->parameters());
  }

  SECTION("false stops it with Interrupted, and the next call runs as if nothing had happened") {
    int calls = 0;
    RecognizeOptions o;
    o.fit.control.callback = [&](double f) { return ++calls < 3 && f < 0.5; };
    try {
      recognize(region, o);
      FAIL("the call was not stopped");
    } catch (const Interrupted& e) {
      CHECK(std::string(e.what()) == "stopped by its callback");
    }
    CHECK(calls == 3);             // (not asked again once it said stop)
    CHECK_FALSE(stop_requested()); // (nothing process-wide)
    const Recognition again = recognize(region, plain);
    CHECK(again.type == reference.type);
  }

  SECTION("two calls at once: the one stopped stops, the other finishes with its answer") {
    std::atomic<bool> stopped{false}, finished{false};
    std::thread a([&] {
      RecognizeOptions o;
      o.fit.control.callback = [](double) { return false; };
      try {
        recognize(region, o);
      } catch (const Interrupted&) {
        stopped = true;
      }
    });
    std::thread b([&] {
      RecognizeOptions o;
      o.fit.control.callback = [](double) { return true; };
      finished = recognize(region, o).type == reference.type;
    });
    a.join();
    b.join();
    CHECK(stopped);
    CHECK(finished);
  }

  SECTION("a set-up and a track stop so too") {
    CallControl stop;
    stop.callback = [](double) { return false; };
    CHECK_THROWS_AS(prepare_region(bump_scan(4000, 3), "scan", Engine::cgal, nullptr, stop), Interrupted);
    const std::vector<Vec3> c = helix_centerline(5, 6, 1, 400);
    ScanOptions so;
    so.points = 12000, so.noise = 0.01, so.seed = 4, so.with_normals = false;
    const Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 32), so);
    const PointSetDistance data(g.points);
    const Vec3 start = c[200] + any_perpendicular((c[201] - c[199]).normalized());
    TrackOptions o;
    int steps = 0;
    o.control.callback = [&](double f) { return f == 0 || ++steps < 5; };
    CHECK_THROWS_AS(track_tube(data, start, o), Interrupted);
    CHECK(steps == 5);
    std::vector<double> seen;
    o.control.callback = [&](double f) {
      seen.push_back(f);
      return true;
    };
    const Track t = track_tube(data, start, o);
    CHECK(t.steps.size() > 10);
    CHECK(seen.size() > t.steps.size() / 2);
    CHECK(seen.back() == 1);
  }
}

TEST_CASE("a read is controlled as the other long calls are", "[control]") {
  const std::string path = std::string(FFIT_DATA_DIR) + "/pcl/lamppost.xyz";
  ReadOptions o;
  std::vector<double> seen;
  o.control.callback = [&](double f) {
    seen.push_back(f);
    return true;
  };
  const Geometry g = read_geometry(path, o);
  CHECK(g.points.size() > 1000);
  REQUIRE(seen.size() >= 2);
  CHECK(seen.front() == 0);
  CHECK(seen.back() == 1);
  o.control.callback = [](double) { return false; };
  CHECK_THROWS_AS(read_geometry(path, o), Interrupted);
}

TEST_CASE("a call's threads are its own, and its answers the same on any number", "[control]") {
  const int outside = max_threads();
  int inside = -1;
  CallControl one;
  one.threads = 1;
  run_controlled(one, [&] { inside = max_threads(); });
  CHECK(inside == 1);
  CHECK(max_threads() == outside); // (the process's limit untouched)
  CallControl bad;
  bad.threads = -1;
  CHECK_THROWS_AS(run_controlled(bad, [] {}), InvalidArgument);

  const Region region = prepare_region(bump_scan(3000, 5));
  RecognizeOptions o1, o2;
  o1.fit.control.threads = 1, o2.fit.control.threads = 2;
  const Recognition r1 = recognize(region, o1), r2 = recognize(region, o2);
  REQUIRE(r1.candidates.size() == r2.candidates.size());
  for (std::size_t k = 0; k < r1.candidates.size(); ++k)
    CHECK(r1.candidates[k].fitted->parameters() == r2.candidates[k].fitted->parameters());
}

TEST_CASE("the library checks its options' ranges as the CLI does", "[control]") {
  const Region region = prepare_region(bump_scan(2000, 7));
  const auto refused = [&](const FitOptions& f, const std::string& words) {
    RecognizeOptions o;
    o.fit = f;
    CHECK_THROWS_WITH(recognize(region, o), Catch::Contains(words));
    CHECK_THROWS_WITH(fit_template(region, TemplateType::bump, f), Catch::Contains(words));
  };
  FitOptions f;
  f.max_iterations = 0;
  refused(f, "FitOptions::max_iterations 0");
  f = {}, f.fine_density = 1;
  refused(f, "FitOptions::fine_density 1");
  f = {}, f.truncation = std::numeric_limits<double>::quiet_NaN();
  refused(f, "FitOptions::truncation");
  f = {}, f.coarse_points = 0;
  refused(f, "FitOptions::coarse_points 0");
  f = {}, f.lambda = {1, -0.5, 0.5};
  refused(f, "FitOptions::lambda -0.5");
  RecognizeOptions ro;
  ro.ambiguity = -1;
  CHECK_THROWS_WITH(recognize(region, ro), Catch::Contains("RecognizeOptions::ambiguity"));

  const PointSetDistance data(region.points);
  TrackOptions t;
  t.step = -1;
  CHECK_THROWS_WITH(track_tube(data, region.points[0], t), Catch::Contains("TrackOptions::step -1"));
  t = {}, t.max_steps = 0;
  CHECK_THROWS_WITH(track_ridge(data, region.points[0], t), Catch::Contains("TrackOptions::max_steps 0"));
  t = {}, t.direction = Vec3::Zero();
  CHECK_THROWS_WITH(track_tube(data, region.points[0], t), Catch::Contains("TrackOptions::direction"));
}

TEST_CASE("a scan in memory is checked as a file is", "[control][input]") {
  Geometry g = bump_scan(500, 9);
  g.points[17] = Point(std::numeric_limits<double>::quiet_NaN(), 0, 0);
  CHECK_THROWS_WITH(prepare_region(g, "my scan"), "my scan: point 17 has a non-finite coordinate (NaN or Inf)");
  g = bump_scan(500, 9);
  g.points[3] = Point(0, std::numeric_limits<float>::max(), 0);
  CHECK_THROWS_WITH(prepare_region(g, "my scan"),
                    Catch::StartsWith("my scan: point 3 has the coordinate") && Catch::Contains("FLT_MAX"));
  g = bump_scan(500, 9);
  g.normals.resize(10);
  CHECK_THROWS_WITH(prepare_region(g, "my scan"), "my scan: 10 normals for 500 points (none, or one a point)");
  g = bump_scan(500, 9);
  g.faces.push_back({0, 1, 900});
  CHECK_THROWS_WITH(prepare_region(g, "my scan"), "my scan: face 0 refers to vertex 900 of 500");
}

TEST_CASE("a fit's, a recognition's and a track's reports are written and read back by the library",
          "[control][report]") {
  const Region region = prepare_region(bump_scan(3000, 11));
  const Recognition r = recognize(region);
  REQUIRE(r.type == TemplateType::bump);
  const FitResult& bump = r.candidates[0];
  const FittedFeature back = parse_report(fit_report(bump), "the fit's report");
  REQUIRE(back.single);
  CHECK_FALSE(back.is_track);
  CHECK(back.single->type() == TemplateType::bump);
  // (the report's numbers read back as the same doubles; its pose, a center, normal and axis, turns
  // back into a rotation vector to rounding)
  CHECK((back.single->parameters() - bump.fitted->parameters()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(back.single->base_patch()->length_x == bump.fitted->base_patch()->length_x);
  const FittedFeature chosen = parse_report(recognition_report(r), "the recognition's report");
  REQUIRE(chosen.single);
  CHECK((chosen.single->parameters() - bump.fitted->parameters()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK_THROWS_WITH(parse_report("{\"template\": \"bump\"}", "broken.json"), Catch::StartsWith("broken.json: "));

  const std::vector<Vec3> c = helix_centerline(5, 6, 1, 400);
  ScanOptions so;
  so.points = 12000, so.noise = 0.01, so.seed = 4, so.with_normals = false;
  const Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 32), so);
  const Track t = track_tube(PointSetDistance(g.points), c[200] + any_perpendicular((c[201] - c[199]).normalized()));
  const FittedFeature tb = parse_report(track_report(t, Estimator::bspline), "the track's report");
  REQUIRE(tb.is_track);
  REQUIRE(tb.track.steps.size() == t.steps.size());
  for (std::size_t k = 0; k < t.steps.size(); ++k) CHECK((tb.track.steps[k].center - t.steps[k].center).norm() == 0);
}
