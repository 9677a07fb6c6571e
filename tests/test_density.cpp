// Scans sampled unevenly: a part of the surface scanned again and again (a dense cluster holding
// most of the points), a pile of points on one spot, a glitch far off beyond a gap. Points inside
// the scan's extent are data: a cluster neither detaches the rest of the scan nor erases its
// feature, and whatever the region leaves out is counted and said.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <random>

#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "support.h"

using namespace ffit;

namespace {

// A feature's generated scan and its truth.
struct Scan {
  std::string type;
  std::unique_ptr<FeatureTemplate> truth;
  Geometry points;
  double L = 10, noise = 0;
};

// Scan `k` of the suite (its truth in the canonical form a fit reports): the types in turn at random poses, sizes,
// aspect ratios and noise (0.02% to 1% of the patch).
Scan feature_scan(int k, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Scan s;
  s.L = 8 + 12 * u(rng);
  const double L = s.L;
  const double tilt = 30 * M_PI / 180 * u(rng), az = 2 * M_PI * u(rng), spin = 2 * M_PI * u(rng);
  const Vec3 n(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
  const Pose pose = Pose::from_axes(Vec3(L * (u(rng) - 0.5), L * (u(rng) - 0.5), L * (u(rng) - 0.5)), n,
                                    Vec3(std::cos(spin), std::sin(spin), 0.3 * (u(rng) - 0.5)));
  Patch patch;
  patch.center = pose.center, patch.reference = pose.axis(), patch.length_x = patch.length_y = L;
  s.noise = L * std::pow(10.0, -3.7 + 1.7 * u(rng)); // 0.0002 L to 0.01 L
  switch (k % 4) {
    case 0: {
      BumpParams p;
      p.pose = pose, p.radius_u = (0.15 + 0.12 * u(rng)) * L, p.height = (0.08 + 0.12 * u(rng)) * L;
      p.radius_v = p.radius_u / (1 + 1.5 * u(rng));
      s.truth = std::make_unique<BumpTemplate>(p, patch), s.type = "bump";
      break;
    }
    case 1: {
      RidgeParams p;
      p.pose = pose, p.half_width = (0.08 + 0.1 * u(rng)) * L, p.height = (0.06 + 0.1 * u(rng)) * L;
      s.truth = std::make_unique<RidgeTemplate>(p, patch), s.type = "ridge";
      break;
    }
    case 2: {
      HoleParams p;
      p.pose = pose, p.radius_u = (0.12 + 0.1 * u(rng)) * L;
      p.radius_v = p.radius_u / (1 + 1.2 * u(rng));
      s.truth = std::make_unique<HoleTemplate>(p, patch), s.type = "hole";
      break;
    }
    default: {
      StepParams p;
      p.pose = pose, p.half_width = (0.08 + 0.1 * u(rng)) * L,
      p.height = (u(rng) < 0.5 ? -1 : 1) * (0.06 + 0.1 * u(rng)) * L;
      s.truth = std::make_unique<StepTemplate>(p, patch), s.type = "step";
      break;
    }
  }
  ScanOptions o;
  o.points = 4000 + static_cast<std::size_t>(4000 * u(rng));
  o.noise = s.noise;
  o.seed = static_cast<unsigned>(rng());
  o.with_normals = false;
  s.points = sample_template(*s.truth, o, 90);
  s.truth->kind().canonicalize(*s.truth, false);
  return s;
}

// `scan` with a part of it scanned again and again: the points within a square of side `side`
// about `at` (in the truth's frame) repeated until they are `share` of the whole, each copy moved
// in the base plane by up to half the scan's spacing and given fresh noise along the base's
// normal (a patch re-scanned, not copies of its points).
Geometry with_cluster(const Scan& scan, const Vec3& at, double side, double share, unsigned seed) {
  const Pose& pose = scan.truth->pose();
  std::vector<Vec3> inside;
  for (const Point& p : scan.points.points) {
    const Vec3 l = pose.to_local(to_eigen(p)) - at;
    if (std::abs(l.x()) <= side / 2 && std::abs(l.y()) <= side / 2) inside.push_back(to_eigen(p));
  }
  REQUIRE(!inside.empty());
  Geometry out = scan.points;
  const double spacing = scan.L / std::sqrt(static_cast<double>(scan.points.points.size()));
  const auto extra = static_cast<std::size_t>(share / (1 - share) * static_cast<double>(scan.points.points.size()));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-spacing / 2, spacing / 2);
  std::normal_distribution<double> noise(0, scan.noise);
  for (std::size_t k = 0; k < extra; ++k) {
    const Vec3& p = inside[k % inside.size()];
    out.points.push_back(to_point(p + jitter(rng) * pose.axis() + jitter(rng) * pose.v() + noise(rng) * pose.normal()));
  }
  return out;
}

// The intrinsic parameters of the recognized candidate of `type` (empty when another type won).
std::optional<Eigen::VectorXd> recognized(const Region& region, const std::string& type) {
  const Recognition r = recognize(region);
  INFO("recognized " << to_string(r.type));
  if (to_string(r.type) != type) return std::nullopt;
  for (const FitResult& c : r.candidates)
    if (to_string(c.type) == type) return c.fitted->parameters().tail(c.fitted->parameters().size() - 6);
  return std::nullopt;
}

} // namespace

TEST_CASE("a dense cluster of most of the points neither detaches the scan nor erases its feature",
          "[density][robustness]") {
  // 24 scans (the types in turn) with a re-scanned patch of 2% to 6% of the patch's side holding
  // 50% to 90% of the points, on the feature, at its edge or in a corner: the type recognized as
  // without the cluster, its intrinsic parameters within 3 standard errors and 5% of the truth's
  // (the cluster, thinned to three times the density of the rest, is still more of the points
  // where it is) as without it, the cluster thinned and said, nothing detached
  std::mt19937 rng(20261224);
  std::uniform_real_distribution<double> u(0, 1);
  const auto every = test::suite_every();
  int right = 0, cases = 0;
  for (int k = 0; k < 24; ++k) {
    const Scan scan = feature_scan(k, rng);
    const double side = (0.02 + 0.04 * u(rng)) * scan.L, share = 0.5 + 0.4 * u(rng);
    const int place = k % 3;
    const double off = place == 0 ? 0.0 : 0.15 * scan.L;
    const double turn = 2 * M_PI * u(rng);
    Vec3 at(off * std::cos(turn), off * std::sin(turn), 0);
    if (place == 2) at = Vec3(0.35 * scan.L * (u(rng) < 0.5 ? -1 : 1), 0.35 * scan.L * (u(rng) < 0.5 ? -1 : 1), 0);
    const unsigned seed = static_cast<unsigned>(rng());
    if (static_cast<std::size_t>(k) % every != 0) continue;
    if (scan.type == "hole" && place < 2)
      at = Vec3(0.4 * scan.L * std::cos(turn), 0.4 * scan.L * std::sin(turn), 0); // (not in its void)
    INFO("scan " << k << ": a " << scan.type << ", L " << scan.L << ", noise " << scan.noise << ", cluster of side "
                 << side << " at " << at.transpose() << ", " << share << " of the points");
    const Region clean = prepare_region(scan.points, "clean");
    const Recognition reference = recognize(clean);
    REQUIRE(to_string(reference.type) == scan.type);
    const FitResult* fit = nullptr;
    for (const FitResult& c : reference.candidates)
      if (to_string(c.type) == scan.type) fit = &c;
    const Geometry g = with_cluster(scan, at, side, share, seed);
    INFO("with the cluster: " << g.points.size() << " points");
    const Region region = prepare_region(g, "clustered");
    ++cases;
    CHECK(region.detached == 0);
    CHECK(region.thinned > 0);
    REQUIRE(region.source.size() == region.points.size());
    const std::optional<FitWarning> said = points_left_out(region);
    REQUIRE(said);
    CHECK(said->message.find("thinned") != std::string::npos);
    const Recognition r = recognize(region);
    CHECK(to_string(r.type) == scan.type);
    if (to_string(r.type) != scan.type) continue;
    const FitResult* clustered = nullptr;
    for (const FitResult& c : r.candidates)
      if (to_string(c.type) == scan.type) clustered = &c;
    // the intrinsic parameters against the truth's, with and without the cluster
    const Eigen::VectorXd truth = scan.truth->parameters().tail(clustered->standard_errors.intrinsic.size());
    bool within = true;
    for (const FitResult* f : {fit, clustered}) {
      const Eigen::VectorXd q = f->fitted->parameters().tail(truth.size());
      for (Eigen::Index i = 0; i < truth.size(); ++i) {
        const double tolerance = 3 * f->standard_errors.intrinsic[i] + 0.05 * std::abs(truth[i]);
        INFO((f == fit ? "without" : "with") << " the cluster, parameter " << i << ": " << q[i] << " against "
                                             << truth[i] << " (tolerance " << tolerance << ")");
        CHECK(std::abs(q[i] - truth[i]) <= tolerance);
        within = within && std::abs(q[i] - truth[i]) <= tolerance;
      }
    }
    right += within;
  }
  std::printf("\ndense clusters: %d of %d scans recognized with the truth's parameters\n", right, cases);
}

TEST_CASE("a pile of copies of one point inside the scan is thinned, and a glitch beyond a gap detached",
          "[density][robustness]") {
  std::mt19937 rng(7);
  const Scan scan = feature_scan(0, rng); // a bump
  const Region clean = prepare_region(scan.points, "clean");
  const std::optional<Eigen::VectorXd> q0 = recognized(clean, "bump");
  REQUIRE(q0);
  // twice as many copies of one point of the plate as the scan has points (a scanner that stalled)
  Geometry pile = scan.points;
  const Point spot = scan.points.points[17];
  for (std::size_t k = 0; k < 2 * scan.points.points.size(); ++k) pile.points.push_back(spot);
  const Region piled = prepare_region(pile, "pile");
  CHECK(piled.detached == 0);
  // (all but one of the pile's points, and a few of the scan's beside it, whose neighbours they were)
  CHECK(piled.thinned >= 2 * scan.points.points.size());
  CHECK(piled.thinned <= 2 * scan.points.points.size() + 10);
  const std::optional<Eigen::VectorXd> q = recognized(piled, "bump");
  REQUIRE(q);
  CHECK(((*q) - *q0).cwiseAbs().maxCoeff() < 0.01 * scan.L);
  // the pile's points are the input's: the region's `source` names the one it kept (the first)
  CHECK(std::count(piled.source.begin(), piled.source.end(), 17u) == 1);
  CHECK(std::count_if(piled.source.begin(), piled.source.end(),
                      [&](std::uint32_t i) { return i >= scan.points.points.size(); }) == 0);
  // a pile far beyond the scan (a thousand region sizes, past an empty gap; a third of the points)
  // is detached, not thinned
  Geometry far = scan.points;
  const std::size_t copies = scan.points.points.size() / 2;
  for (std::size_t k = 0; k < copies; ++k) far.points.emplace_back(spot.x() + 1000 * scan.L, spot.y(), spot.z());
  const Region detached = prepare_region(far, "far");
  CHECK(detached.detached == copies);
  CHECK(detached.thinned == 0);
  REQUIRE(points_left_out(detached));
  CHECK(points_left_out(detached)->message.find("detached") != std::string::npos);
  // twice as many far off as the scan's points (the median among them): thinned to one, which is
  // then detached; the region is the scan's
  for (std::size_t k = 0; k < 3 * copies; ++k) far.points.emplace_back(spot.x() + 1000 * scan.L, spot.y(), spot.z());
  const Region most = prepare_region(far, "far");
  CHECK(most.points.size() == clean.points.size());
  CHECK(most.detached + most.thinned == 4 * copies);
  // points along the scan's own extent, however far from a dense cluster's median, stay
  Geometry strip;
  for (int i = 0; i < 3000; ++i)
    strip.points.emplace_back(0.01 * (i % 40), 0.01 * (i / 40), 0); // a dense 0.4 x 0.75 corner
  for (int i = 0; i < 1500; ++i)
    strip.points.emplace_back(0.2 * (i % 50), 0.2 * (i / 50), 0.001 * (i % 7)); // the plate, 10 x 6
  const Region whole = prepare_region(strip, "strip");
  CHECK(whole.detached == 0);
  CHECK(whole.thinned > 0);
  CHECK(whole.spacing * whole.scale == Approx(0.2).epsilon(0.1)); // the plate's, not the corner's
  CHECK(!points_left_out(clean));
}

TEST_CASE("a tube with a dense cluster at one end is tracked from its axis", "[density][extend]") {
  // a cylinder of radius 1 and length 10, 4,000 points, with 8,000 more on a patch at one end
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Point> points;
  for (int i = 0; i < 4000; ++i) {
    const double t = 2 * M_PI * u(rng), s = 10 * u(rng) - 5;
    points.emplace_back(s, std::cos(t), std::sin(t));
  }
  for (int i = 0; i < 8000; ++i) {
    const double t = 0.3 * u(rng), s = 4.8 + 0.2 * u(rng);
    points.emplace_back(s, std::cos(t), std::sin(t));
  }
  const Track track = track_tube(PointSetDistance(points), Vec3(0, 0, 0));
  REQUIRE(track.steps.size() >= 8);
  for (const TrackStep& s : track.steps) CHECK(s.value("radius") == Approx(1).epsilon(0.02));
  CHECK(track.length > 8);
}

TEST_CASE("stray points about a surface are no sparser surface: nothing is thinned for them", "[density][robustness]") {
  // scans of every type, flat and tilted, with 5% to 25% stray points in their bounding box (flat:
  // a slab as thin as the feature is tall, where strays look like a second, sparser sheet): none
  // of them thinned; with a dense cluster beside the strays, the cluster thinned and the type kept
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 8; ++k) {
    Scan scan = feature_scan(k, rng);
    if (k % 2 == 0) { // untilted: the strays' box a slab
      const Pose flat = Pose::from_axes(scan.truth->pose().center, Vec3::UnitZ(), Vec3::UnitX());
      scan.truth = transformed(
          *scan.truth, flat.matrix() * scan.truth->pose().matrix().transpose(),
          flat.center - flat.matrix() * scan.truth->pose().matrix().transpose() * scan.truth->pose().center, 1.0);
    }
    ScanOptions o;
    o.points = 6000, o.noise = scan.noise, o.seed = 100 + static_cast<unsigned>(k), o.with_normals = false;
    o.outlier_fraction = 0.05 + 0.2 * u(rng);
    scan.points = sample_template(*scan.truth, o, 90);
    INFO("scan " << k << ": a " << scan.type << ", " << o.outlier_fraction << " stray");
    const Region region = prepare_region(scan.points, "strays");
    CHECK(region.thinned == 0);
    CHECK(region.detached == 0);
    if (static_cast<std::size_t>(k) % test::suite_every() != 0 || o.outlier_fraction > 0.15) continue;
    const Geometry g = with_cluster(scan, Vec3(0.35 * scan.L, -0.35 * scan.L, 0), 0.04 * scan.L, 0.6, 5);
    const Region clustered = prepare_region(g, "strays and a cluster");
    CHECK(clustered.thinned > 0);
    CHECK(to_string(recognize(clustered).type) == scan.type);
  }
}
