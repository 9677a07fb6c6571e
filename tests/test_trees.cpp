// extend/: branching tubes. Generated trees (Y junctions at several opening
// angles and radius ratios, T junctions, a three-level tree; noise, strays) are tracked from one
// point on a wall (branches are followed by default), and every tube of the tree is checked
// against its known centerline and radius. FFIT_DEBUG_TREES=1 prints each branch found; FFIT_TREES_CASE=N
// runs only case N of the junctions' suite.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "ffit/distance/distance.h"
#include "ffit/extend/track.h"
#include "ffit/templates/shapes.h"
#include "support.h"

using namespace ffit;

namespace {

// One tube of a tree: its centerline (from the end where it leaves its parent) and its radius.
struct TrueTube {
  std::vector<Vec3> c;
  double r = 1;
  std::vector<double> arc;

  void finish() {
    arc.assign(c.size(), 0.0);
    for (std::size_t i = 1; i < c.size(); ++i) arc[i] = arc[i - 1] + (c[i] - c[i - 1]).norm();
  }
  // the distance from p to the centerline, and the arc length of its foot
  std::pair<double, double> foot(const Vec3& p) const {
    double best = std::numeric_limits<double>::infinity(), at = 0;
    for (std::size_t i = 0; i + 1 < c.size(); ++i) {
      const Vec3 d = c[i + 1] - c[i];
      const double t = std::clamp((p - c[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      const double dist = (c[i] + t * d - p).norm();
      if (dist < best) best = dist, at = arc[i] + t * d.norm();
    }
    return {best, at};
  }
};

// A tree: its tubes and the points where they meet (with the largest radius meeting there).
struct TrueTree {
  std::vector<TrueTube> tubes;
  std::vector<std::pair<Vec3, double>> junctions;
};

// A straight centerline from `a`, `length` along `d`, bending by `bend` radians (about `side`)
// over its length.
std::vector<Vec3> limb(const Vec3& a, const Vec3& d, double length, double bend = 0, const Vec3& side = Vec3::UnitY()) {
  std::vector<Vec3> c;
  const int n = 200;
  Vec3 p = a, t = d.normalized();
  const Eigen::AngleAxisd turn(bend / n, side.normalized());
  for (int i = 0; i <= n; ++i) {
    c.push_back(p);
    p += length / n * t;
    t = turn * t;
  }
  return c;
}

// The tree's surface sampled at `density` points per unit of area, with Gaussian noise of
// `noise` times the smallest radius and `strays` of uniform outliers.
PointSetDistance scan_of(const TrueTree& tree, double density, double noise, double strays, unsigned seed) {
  double smallest = std::numeric_limits<double>::infinity(), area = 0;
  std::vector<TreeTube> tubes;
  for (const TrueTube& t : tree.tubes) {
    smallest = std::min(smallest, t.r), area += 2 * M_PI * t.r * t.arc.back();
    tubes.push_back({t.c, t.r});
  }
  ScanOptions o;
  o.points = static_cast<std::size_t>(density * area);
  o.noise = noise * smallest, o.seed = seed, o.with_normals = false, o.outlier_fraction = strays;
  return PointSetDistance(sample_tube_tree(tubes, o).points);
}

// How the track matches the tree, away from its junctions (1.5 of the largest radius meeting
// there): the worst step center over its tube's radius, the worst radius (relative), the least
// share of a tube's centerline that steps cover (its arc within a radius of a step's foot), and
// how many steps lie on no tube (over half a radius from every centerline).
struct TreeErrors {
  double center = 0, radius = 0, covered = 1;
  std::size_t steps = 0, stray_steps = 0, branches = 0;
};
TreeErrors compare(const Track& t, const TrueTree& tree) {
  TreeErrors e;
  std::vector<TrackBranch> branches = t.branches;
  if (branches.empty()) branches.push_back({0, -1, t.steps, t.stopped_because, t.stopped_back});
  e.branches = branches.size();
  const auto near_junction = [&](const Vec3& p, double extra) {
    for (const auto& [at, r] : tree.junctions)
      if ((p - at).norm() < 1.5 * r + extra) return true;
    return false;
  };
  std::vector<std::vector<double>> feet(tree.tubes.size());
  for (const TrackBranch& b : branches) {
    if (std::getenv("FFIT_DEBUG_TREES"))
      std::printf(" branch %d of %d: %zu steps, stopped %s / %s\n", b.id, b.parent, b.steps.size(),
                  to_string(b.stopped_because).c_str(), to_string(b.stopped_inward).c_str());
    for (const TrackStep& s : b.steps) {
      ++e.steps;
      std::size_t best = 0;
      double off = std::numeric_limits<double>::infinity(), arc = 0;
      for (std::size_t k = 0; k < tree.tubes.size(); ++k) {
        const auto [d, a] = tree.tubes[k].foot(s.center);
        if (d / tree.tubes[k].r < off) off = d / tree.tubes[k].r, best = k, arc = a;
      }
      if (std::getenv("FFIT_DEBUG_TREES"))
        std::printf(
            "  branch %d step %d: tube %zu arc %.2f, center off %.3f r, radius %.4f (%.4f; %.4f x %.4f, axis %.3f %.3f "
            "%.3f, objective %.3g, %d iterations, %zu points)%s\n",
            b.id, s.index, best, arc, off, s.local_radius(), tree.tubes[best].r, s.value("radius_u"),
            s.value("radius_v"), s.axis.x(), s.axis.y(), s.axis.z(), s.objective, s.iterations, s.points,
            near_junction(s.center, 0) ? " (junction)" : "");
      if (near_junction(s.center, 0)) continue;
      if (off > 0.5) {
        ++e.stray_steps;
        continue;
      }
      feet[best].push_back(arc);
      e.center = std::max(e.center, off);
      e.radius = std::max(e.radius, std::abs(s.local_radius() / tree.tubes[best].r - 1));
    }
  }
  for (std::size_t k = 0; k < tree.tubes.size(); ++k) {
    const TrueTube& tube = tree.tubes[k];
    std::size_t seen = 0, all = 0;
    for (std::size_t i = 0; i < tube.c.size(); ++i) {
      // (a tube's end at a junction, and the ends of the scan, which a step's half length may not reach)
      if (near_junction(tube.c[i], tube.r) || tube.arc[i] < 0.5 * tube.r ||
          tube.arc[i] > tube.arc.back() - 0.5 * tube.r)
        continue;
      ++all;
      bool near = false;
      for (double a : feet[k]) near = near || std::abs(a - tube.arc[i]) <= tube.r;
      seen += near;
    }
    if (all) e.covered = std::min(e.covered, static_cast<double>(seen) / static_cast<double>(all));
  }
  return e;
}

// A Y: a trunk of radius 1 along z up to the origin, two branches leaving it at +-opening/2 in
// the xz plane, of radii `ratio` and `ratio2` of it, bending gently away.
TrueTree y_tree(double opening, double ratio, double ratio2) {
  TrueTree t;
  const double h = 0.5 * opening;
  t.tubes.push_back({limb(Vec3(0, 0, -12), Vec3::UnitZ(), 12), 1.0});
  t.tubes.push_back({limb(Vec3::Zero(), Vec3(std::sin(h), 0, std::cos(h)), 14 * ratio, 0.3, Vec3::UnitY()), ratio});
  t.tubes.push_back({limb(Vec3::Zero(), Vec3(-std::sin(h), 0, std::cos(h)), 14 * ratio2, -0.3, Vec3::UnitY()), ratio2});
  for (TrueTube& tube : t.tubes) tube.finish();
  t.junctions.push_back({Vec3::Zero(), 1.0});
  return t;
}

// A T: a straight tube of radius 1 along x, 24 long, and a side branch from its middle at
// `angle` to it (90 degrees: a T), of radius `ratio`.
TrueTree t_tree(double angle, double ratio) {
  TrueTree t;
  t.tubes.push_back({limb(Vec3(-12, 0, 0), Vec3::UnitX(), 24), 1.0});
  t.tubes.push_back({limb(Vec3::Zero(), Vec3(std::cos(angle), std::sin(angle), 0), 12, 0.2, Vec3::UnitZ()), ratio});
  for (TrueTube& tube : t.tubes) tube.finish();
  t.junctions.push_back({Vec3::Zero(), 1.0});
  return t;
}

// A three-level tree: a trunk of radius 1, two branches of 0.8 at +-35 degrees, each dividing
// again into two of 0.64 (and 0.5 on one side) at +-35 degrees about its direction, in a plane
// turned 90 degrees from the first division's.
TrueTree three_levels() {
  TrueTree t;
  t.tubes.push_back({limb(Vec3(0, 0, -10), Vec3::UnitZ(), 10), 1.0});
  const double h = 35 * M_PI / 180;
  for (const double side : {1.0, -1.0}) {
    const Vec3 d(side * std::sin(h), 0, std::cos(h));
    t.tubes.push_back({limb(Vec3::Zero(), d, 9), 0.8});
    const Vec3 at = 9 * d;
    t.junctions.push_back({at, 0.8});
    const Vec3 across = Vec3::UnitY();
    for (const double turn : {1.0, -1.0}) {
      const Vec3 e = Eigen::AngleAxisd(turn * h, d.cross(across).normalized()) * d;
      t.tubes.push_back({limb(at, (e + turn * 0.0 * across).normalized(), 9, 0.2, d.cross(e).normalized()),
                         side > 0 ? 0.64 : (turn > 0 ? 0.64 : 0.5)});
    }
  }
  for (TrueTube& tube : t.tubes) tube.finish();
  t.junctions.push_back({Vec3::Zero(), 1.0});
  return t;
}

// The tree moved: turned by R, scaled by s about the origin, then moved by o.
TrueTree posed(TrueTree t, const Mat3& R, double s, const Vec3& o) {
  for (TrueTube& tube : t.tubes) {
    for (Vec3& p : tube.c) p = o + s * R * p;
    tube.r *= s;
    tube.finish();
  }
  for (auto& [at, r] : t.junctions) at = o + s * R * at, r *= s;
  return t;
}

// A start on the wall of tube k, a third of the way along it.
Vec3 start_on(const TrueTree& tree, std::size_t k) {
  const TrueTube& tube = tree.tubes[k];
  const std::size_t m = tube.c.size() / 3;
  return tube.c[m] + tube.r * (tube.c[m + 1] - tube.c[m]).unitOrthogonal();
}

// Tracks the tree from `start` (branches are followed by default) and checks it: as many
// junctions as the tree has, no step on no tube, and away from the junctions centers within
// 0.05 r, radii within 3%, every tube 90% covered.
void check_tree(const char* what, const PointSetDistance& data, const Vec3& start, const TrueTree& tree) {
  const Track t = track_tube(data, start);
  const TreeErrors e = compare(t, tree);
  std::printf(
      "%s: %zu branches, %zu junctions, %zu steps (%zu on no tube), center within %.3f r, radius within %.2f%%, every "
      "tube %.0f%% covered\n",
      what, e.branches, t.junctions.size(), e.steps, e.stray_steps, e.center, 100 * e.radius, 100 * e.covered);
  CHECK(t.junctions.size() == tree.junctions.size());
  CHECK(e.stray_steps == 0);
  CHECK(e.center <= 0.05);
  CHECK(e.radius <= 0.03);
  CHECK(e.covered >= 0.9);
}

} // namespace

TEST_CASE("tracking branching tubes: Y and T junctions", "[extend][tree]") {
  struct Case {
    std::string name;
    TrueTree tree;
  };
  std::vector<Case> cases;
  for (const double opening : {60.0, 90.0, 120.0})
    for (const auto& [r1, r2] : {std::pair{0.8, 0.8}, std::pair{0.8, 0.55}}) {
      char name[80];
      std::snprintf(name, sizeof name, "Y opening %.0f deg, radii %.2f and %.2f", opening, r1, r2);
      cases.push_back({name, y_tree(opening * M_PI / 180, r1, r2)});
    }
  for (const double angle : {90.0, 60.0})
    for (const double ratio : {0.5, 0.8}) {
      char name[80];
      std::snprintf(name, sizeof name, "side branch at %.0f deg, radius %.1f", angle, ratio);
      cases.push_back({name, t_tree(angle * M_PI / 180, ratio)});
    }
  std::size_t count = 0, ran = 0;
  for (const Case& c : cases)
    for (const double noise : {0.0002, 0.01, 0.03}) {
      if (count++ % test::suite_every()) continue;
      if (const char* only = std::getenv("FFIT_TREES_CASE"); only && std::atoi(only) != static_cast<int>(count - 1))
        continue;
      ++ran;
      // each in a pose of its own (turned, scaled by 0.05 to 20), started on one of its tubes in turn
      const Mat3 R = Eigen::AngleAxisd(0.7 * static_cast<double>(count),
                                       Vec3(1, 2, 3 + static_cast<double>(count % 4)).normalized())
                         .toRotationMatrix();
      const double scale = std::pow(10.0, -1.3 + 2.6 * static_cast<double>((count * 7) % 11) / 10);
      const TrueTree tree = posed(c.tree, R, scale, Vec3(3, -2, 5) * scale);
      const std::size_t on = count % tree.tubes.size();
      const PointSetDistance data =
          scan_of(tree, 150 / (scale * scale), noise, noise == 0.03 ? 0.02 : 0.0, 700 + static_cast<unsigned>(count));
      char what[200];
      std::snprintf(what, sizeof what, "%s, noise %.2f%%, scale %.3g, start on tube %zu", c.name.c_str(), 100 * noise,
                    scale, on);
      check_tree(what, data, start_on(tree, on), tree);
    }
  CHECK(ran > 0);
}

TEST_CASE("tracking a three-level tree from a start in any of its tubes", "[extend][tree]") {
  const TrueTree tree = three_levels();
  std::size_t count = 0;
  for (std::size_t on = 0; on < tree.tubes.size(); ++on)
    for (const double noise : {0.002, 0.02}) {
      if (count++ % test::suite_every()) continue;
      const PointSetDistance data = scan_of(tree, 150, noise, 0.0, 900 + static_cast<unsigned>(count));
      char what[200];
      std::snprintf(what, sizeof what, "three-level tree, noise %.1f%%, start on tube %zu", 100 * noise, on);
      check_tree(what, data, start_on(tree, on), tree);
    }
}

TEST_CASE("a tube crossing itself is one track through the crossing, not a tree", "[extend][tree][crossing]") {
  // a figure eight (lobes 0.5 r apart where it crosses itself) open at the far end of one lobe:
  // the track does not close, so its ends and sides are searched for branches
  const std::vector<Vec3> eight = figure_eight_centerline(10, 0.5, 1200);
  TrueTree tree;
  tree.tubes.push_back({std::vector<Vec3>(eight.begin() + 340, eight.end()), 1.0});
  tree.tubes[0].c.insert(tree.tubes[0].c.end(), eight.begin(), eight.begin() + 260);
  tree.tubes[0].finish();
  for (const double noise : {0.002, 0.02}) {
    const PointSetDistance data = scan_of(tree, 150, noise, 0.0, 77);
    const Track t = track_tube(data, start_on(tree, 0));
    const TreeErrors e = compare(t, tree);
    std::printf(
        "open figure eight, noise %.1f%%: %zu branches, %zu steps, center within %.3f r, radius within %.2f%%, %.0f%% "
        "covered; stopped: %s / %s\n",
        100 * noise, e.branches, e.steps, e.center, 100 * e.radius, 100 * e.covered,
        to_string(t.stopped_because).c_str(), to_string(t.stopped_back).c_str());
    CHECK(t.branches.empty());
    CHECK(t.junctions.empty());
    CHECK(e.center <= 0.05);
    CHECK(e.covered >= 0.9);
  }
}
