// The distance engines behind one interface: Embree's point-set field against CGAL's
// kd-tree, and fits, recognition and a ridge track on both engines giving the same answers.
// Built without Embree, the engine says so.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"

using namespace ffit;

TEST_CASE("an engine not built says so; cgal is always there", "[engine]") {
  CHECK(engine_available(Engine::cgal));
  CHECK(engine_from_string("cgal") == Engine::cgal);
  CHECK(engine_from_string("embree") == Engine::embree);
  CHECK_THROWS_AS(engine_from_string("optix"), InvalidArgument);
  if (!engine_available(Engine::embree)) {
    CHECK_THROWS_AS(require_engine(Engine::embree), InvalidArgument);
    CHECK_THROWS_AS(point_distance({Point(0, 0, 0)}, Engine::embree), InvalidArgument);
  }
}

TEST_CASE("Embree's point-set field answers as CGAL's kd-tree does, far from the origin too", "[engine][embree]") {
  if (!engine_available(Engine::embree)) return; // (the case above checks the refusal)
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (const double offset : {0.0, 1e7}) {
    CAPTURE(offset);
    std::vector<Point> points;
    for (int i = 0; i < 20000; ++i) points.emplace_back(offset + 5 * u(rng), -offset + 3 * u(rng), u(rng));
    const auto cgal = point_distance(points, Engine::cgal), embree = point_distance(points, Engine::embree);
    for (int i = 0; i < 5000; ++i) {
      const Vec3 q = Vec3(offset, -offset, 0) + Vec3(6 * u(rng), 4 * u(rng), 2 * u(rng));
      const Closest a = cgal->closest(q), b = embree->closest(q);
      CHECK(b.distance == Approx(a.distance).epsilon(1e-12).margin(1e-12));
      CHECK((b.point - to_eigen(points[b.index])).norm() == 0);
    }
  }
}

namespace {

// A bump, a ridge, a hole and a step with noise, outliers and a missing quarter.
std::vector<std::unique_ptr<FeatureTemplate>> shapes() {
  const double L = 14;
  Patch patch;
  patch.length_x = patch.length_y = L;
  const Pose pose = Pose::from_axes(Vec3(2, -1, 3), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.4, 0));
  patch.center = pose.center, patch.reference = pose.axis();
  std::vector<std::unique_ptr<FeatureTemplate>> out;
  out.push_back(std::make_unique<BumpTemplate>(BumpParams{pose, 1.6, 3.0, 2.0}, patch));
  out.push_back(std::make_unique<RidgeTemplate>(RidgeParams{pose, 1.2, 1.5}, patch));
  out.push_back(std::make_unique<HoleTemplate>(HoleParams{pose, 2.5, 1.8, 0}, patch));
  out.push_back(std::make_unique<StepTemplate>(StepParams{pose, -1.4, 1.6}, patch));
  return out;
}

} // namespace

TEST_CASE("recognition and fits give the same answers on both engines", "[engine][embree][fitting]") {
  if (!engine_available(Engine::embree)) return;
  for (const auto& truth : shapes()) {
    INFO(truth->name());
    ScanOptions o;
    o.points = 12000, o.noise = 0.05, o.seed = 21, o.outlier_fraction = 0.05, o.with_normals = false;
    const Pose pose = truth->pose();
    o.missing = [pose](const Vec3& p) {
      const Vec3 l = pose.to_local(p);
      return l.x() > 4 && l.y() > 4;
    };
    const Geometry scan = sample_template(*truth, o);
    RecognizeOptions cgal_options, embree_options;
    embree_options.fit.engine = Engine::embree;
    const Recognition a = recognize(prepare_region(scan, "scan", Engine::cgal), cgal_options);
    const Recognition b = recognize(prepare_region(scan, "scan", Engine::embree), embree_options);
    CHECK(to_string(a.type) == truth->name());
    CHECK(b.type == a.type);
    REQUIRE(a.candidates.size() == b.candidates.size());
    for (std::size_t i = 0; i < a.candidates.size(); ++i) {
      const FitResult &x = a.candidates[i], &y = b.candidates[i];
      INFO(to_string(x.type));
      CHECK(x.found == y.found);
      CHECK(y.sigma == Approx(x.sigma).epsilon(1e-6));
      CHECK(y.mdhd == Approx(x.mdhd).epsilon(1e-6));
      const Eigen::VectorXd p = x.fitted->parameters(), q = y.fitted->parameters();
      CHECK((p - q).cwiseAbs().maxCoeff() <= 1e-6 * std::max(1.0, p.cwiseAbs().maxCoeff()));
    }
  }
}

TEST_CASE("a ridge tracked with either engine's start gives the same track", "[engine][embree][extend]") {
  if (!engine_available(Engine::embree)) return;
  const auto z = [](double x, double y) {
    const double t = std::abs(std::hypot(x, y) - 10) / 1.0;
    return t < 1 ? 0.5 * std::pow(1 - t * t, 3) : 0.0;
  };
  ScanOptions so;
  so.points = 30000, so.noise = 0.01, so.seed = 31, so.with_normals = false;
  const PointSetDistance data(sample_surface(height_field(z, -9, 9, 2, 12, 361, 201), so).points);
  TrackOptions a, b;
  b.engine = Engine::embree;
  const Track ta = track_ridge(data, Vec3(0.3, 10, 0.5), a), tb = track_ridge(data, Vec3(0.3, 10, 0.5), b);
  REQUIRE(ta.steps.size() == tb.steps.size());
  for (std::size_t i = 0; i < ta.steps.size(); ++i) CHECK((ta.steps[i].center - tb.steps[i].center).norm() <= 1e-6);
}
