// Distance-query cost: ffit's AABB-tree and kd-tree fields against brute force, on meshes and
// point sets of growing size, with near-surface queries; and the cost of one M(T^I, R)
// evaluation against the raw query cost (the evaluator's overhead ratio).
// usage: bench_distance [REPORT.md]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <functional>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../distance/src/triangle.h" // the closest point on a triangle ffit's back ends use
#include "ffit/distance/distance.h"
#include "ffit/kernel/parallel.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/templates.h"
#include "report.h"
#include "summary.h"

using namespace ffit;
using bench::measure;
using bench::Timing;
using Clock = std::chrono::steady_clock;

namespace {

BumpTemplate test_bump() {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3(0.3, -0.2, 0), Vec3(0.1, 0.05, 1).normalized(), Vec3(1, 0.4, 0));
  p.height = 1.5, p.radius_u = 3, p.radius_v = 2;
  Patch patch;
  patch.length_x = patch.length_y = 12;
  return BumpTemplate(p, patch);
}

std::string fmt(double x, int precision = 3) {
  std::ostringstream s;
  s.precision(precision);
  s << x;
  return s.str();
}

// A timing scaled to a unit (1e6: microseconds per run; 1e9 / n: ns per query): median [q1, q3].
std::string spread(const Timing& t, double scale) {
  return fmt(t.median * scale) + " [" + fmt(t.q1 * scale) + ", " + fmt(t.q3 * scale) + "]";
}

} // namespace

int main(int argc, char** argv) {
  const ThreadLimit one_thread(1); // the single-core figures (report.h says so)
  const std::string report_path = argc > 1 ? argv[1] : "REPORT.md";
  std::ostringstream md;
  md << "# ffit distance benchmarks\n\n"
     << bench::header() << "- figures: median over repeats, [first quartile, third quartile] in brackets\n\n";

  const BumpTemplate bump = test_bump();
  ScanOptions near;
  near.points = 10000, near.noise = 0.05, near.seed = 2;
  const Geometry queries_g = sample_template(bump, near);
  std::vector<Vec3> queries;
  for (const Point& p : queries_g.points) queries.push_back(to_eigen(p));

  md << "## Closest point on a mesh: AABB tree vs brute force\n\n"
     << "Mesh: the bump template digitized at N x N (2 (N-1)^2 triangles). Queries: 10,000 "
     << "near-surface points (samples of the bump plus noise 0.05).\n\n"
     << "| triangles | tree build (ms) | AABB ns/query | brute force ns/query | brute / AABB "
        "|\n|---|---|---|---|---|\n";
  for (int n : {6, 23, 101, 317}) {
    const Geometry mesh = to_geometry(bump.digitize(n).inner);
    const Timing build = measure([&] { MeshDistance field(mesh); }, 5);
    const MeshDistance field(mesh);
    double sink = 0;
    const Timing aabb = measure(
        [&] {
          for (const Vec3& q : queries) sink += field.distance(q);
        },
        7);
    std::vector<std::array<Vec3, 3>> tris;
    for (const Face& f : mesh.faces)
      tris.push_back({to_eigen(mesh.points[f[0]]), to_eigen(mesh.points[f[1]]), to_eigen(mesh.points[f[2]])});
    // brute force on a subset of queries when the mesh is large, scaled per query
    const std::size_t brute_queries = tris.size() > 5000 ? 200 : queries.size();
    const Timing brute = measure(
        [&] {
          for (std::size_t i = 0; i < brute_queries; ++i) {
            double best = 1e300;
            for (const auto& t : tris)
              best = std::min(best,
                              (detail::closest_on_triangle(queries[i], t[0], t[1], t[2]) - queries[i]).squaredNorm());
            sink += best;
          }
        },
        3);
    const double aabb_ns = aabb.median / static_cast<double>(queries.size()) * 1e9;
    const double brute_ns = brute.median / static_cast<double>(brute_queries) * 1e9;
    md << "| " << tris.size() << " | " << fmt(build.median * 1e3) << " [" << fmt(build.q1 * 1e3) << ", "
       << fmt(build.q3 * 1e3) << "] | " << fmt(aabb_ns) << " [" << fmt(aabb.q1 / queries.size() * 1e9) << ", "
       << fmt(aabb.q3 / queries.size() * 1e9) << "] | " << spread(brute, 1e9 / static_cast<double>(brute_queries))
       << " | " << fmt(brute_ns / aabb_ns) << " |\n";
    if (sink == 42) std::puts("");
    std::cerr << "mesh " << tris.size() << " triangles done\n";
  }

  md << "\n## Nearest point in a point set: kd-tree vs brute force\n\n"
     << "| points | tree build (ms) | kd-tree ns/query | brute force ns/query | brute / kd-tree "
        "|\n|---|---|---|---|---|\n";
  for (std::size_t n : {1000, 10000, 100000, 1000000}) {
    ScanOptions o;
    o.points = n, o.seed = 9;
    const Geometry cloud = sample_template(bump, o, 120);
    const Timing build = measure([&] { PointSetDistance field(cloud.points); }, 3);
    const PointSetDistance field(cloud.points);
    double sink = 0;
    const Timing kd = measure(
        [&] {
          for (const Vec3& q : queries) sink += field.distance(q);
        },
        5);
    std::vector<Vec3> pts;
    for (const Point& p : cloud.points) pts.push_back(to_eigen(p));
    const std::size_t brute_queries = n > 50000 ? 50 : 1000;
    const Timing brute = measure(
        [&] {
          for (std::size_t i = 0; i < brute_queries; ++i) {
            double best = 1e300;
            for (const Vec3& p : pts) best = std::min(best, (p - queries[i]).squaredNorm());
            sink += best;
          }
        },
        3);
    const double kd_ns = kd.median / static_cast<double>(queries.size()) * 1e9;
    const double brute_ns = brute.median / static_cast<double>(brute_queries) * 1e9;
    md << "| " << n << " | " << spread(build, 1e3) << " | " << fmt(kd_ns) << " [" << fmt(kd.q1 / queries.size() * 1e9)
       << ", " << fmt(kd.q3 / queries.size() * 1e9) << "] | " << spread(brute, 1e9 / static_cast<double>(brute_queries))
       << " | " << fmt(brute_ns / kd_ns) << " |\n";
    if (sink == 42) std::puts("");
    std::cerr << "point set " << n << " done\n";
  }

  md << "\n## One evaluation of M(T^I, R)\n\n"
     << "R: 10,000 scan points of the bump (noise 0.05) in a kd-tree. T^I digitized at N x N (vertex "
     << "quadrature: one query per vertex). Overhead ratio = (digitize + M) time / (vertices x raw "
     << "kd-tree query time measured above for 10,000 points).\n\n"
     << "*direct*: the quadrature straight from the template's samples (`quadrature(tmpl, layout.inner)`), no mesh "
        "built.\n\n"
     << "| N | vertices | digitize (us) | M (us) | raw queries (us) | overhead ratio | direct: quadrature + M (us) | "
        "direct overhead ratio |\n|---|---|---|---|---|---|---|---|\n";
  {
    const PointSetDistance R(queries_g.points);
    double sink = 0;
    std::vector<Vec3> probe;
    for (int i = 0; i < 2000; ++i) probe.push_back(queries[static_cast<std::size_t>(i) * 5]);
    const Timing raw = measure(
        [&] {
          for (const Vec3& q : probe) sink += R.distance(q);
        },
        7);
    const double raw_per_query = raw.median / static_cast<double>(probe.size());
    for (int n : {5, 10, 30, 60}) {
      const Layout layout = bump.layout(n);
      const Timing dig =
          measure([&] { sink += static_cast<double>(bump.digitize(layout).inner.number_of_vertices()); }, 21);
      const Mesh inner = bump.digitize(layout).inner;
      const Timing m = measure([&] { sink += mdhd(inner, R); }, 21);
      const Timing direct = measure([&] { sink += mdhd(quadrature(bump, layout.inner), R); }, 21);
      const double raw_us = raw_per_query * static_cast<double>(inner.number_of_vertices()) * 1e6;
      md << "| " << n << " | " << inner.number_of_vertices() << " | " << spread(dig, 1e6) << " | " << spread(m, 1e6)
         << " | " << fmt(raw_us) << " | " << fmt((dig.median + m.median) * 1e6 / raw_us) << " | " << spread(direct, 1e6)
         << " | " << fmt(direct.median * 1e6 / raw_us) << " |\n";
    }
    if (sink == 42) std::puts("");
  }
  // The hole's objective, M(T^I, R) - lambda M(T^O, R): both parts' queries against a scan of the hole.
  md << "\n## One evaluation of the objective with T^O: a hole\n\n"
     << "R: 10,000 scan points of a hole (radii 2.5 x 1.6 in a 12 x 12 plate, noise 0.05) in a kd-tree. "
        "`M(T^I, R) - 0.5 M(T^O, R)` by the direct path. *raw* = (T^I + T^O samples) x the raw kd-tree query time on "
        "this R "
        "for points near the data (random order); *raw, same points* = the kd-tree asked for exactly the evaluation's "
        "sample points (T^O's lie over the void, farther from the data, and cost more a query). The second ratio is "
        "the "
        "evaluator's own overhead.\n\n"
     << "| N | T^I samples | T^O samples | objective (us) | raw queries (us) | overhead ratio | raw, same points (us) "
        "| overhead ratio, same points |\n|---|---|---|---|---|---|---|---|\n";
  double worst_ratio = 0;
  {
    HoleParams hp;
    hp.pose = Pose::from_axes(Vec3(0.3, -0.2, 0), Vec3(0.1, 0.05, 1).normalized(), Vec3(1, 0.4, 0));
    hp.radius_u = 2.5, hp.radius_v = 1.6;
    Patch patch;
    patch.length_x = patch.length_y = 12;
    const HoleTemplate hole(hp, patch);
    ScanOptions o;
    o.points = 10000, o.noise = 0.05, o.seed = 4, o.with_normals = false;
    const Geometry scan = sample_template(hole, o, 90);
    const PointSetDistance R(scan.points);
    double sink = 0;
    std::vector<Vec3> probe;
    std::mt19937 rng(8);
    for (int i = 0; i < 2000; ++i)
      probe.push_back(to_eigen(scan.points[rng() % scan.points.size()]) + Vec3(0.03, -0.02, 0.04));
    const Timing raw = measure(
        [&] {
          for (const Vec3& q : probe) sink += R.distance(q);
        },
        7);
    const double raw_per_query = raw.median / static_cast<double>(probe.size());
    for (int n : {5, 12, 30}) {
      const Layout layout = hole.layout(n);
      const Timing t = measure(
          [&] { sink += mdhd(quadrature(hole, layout.inner), R) - 0.5 * mdhd(quadrature(hole, layout.outer), R); }, 21);
      const std::size_t ni = layout.inner.samples.size(), no = layout.outer.samples.size();
      const double raw_us = raw_per_query * static_cast<double>(ni + no) * 1e6;
      std::vector<Vec3> same = quadrature(hole, layout.inner).points;
      for (const Vec3& q : quadrature(hole, layout.outer).points) same.push_back(q);
      const Timing raw_same = measure(
          [&] {
            for (const Vec3& q : same) sink += R.distance(q);
          },
          21);
      worst_ratio = std::max(worst_ratio, t.median / raw_same.median);
      md << "| " << n << " | " << ni << " | " << no << " | " << spread(t, 1e6) << " | " << fmt(raw_us) << " | "
         << fmt(t.median * 1e6 / raw_us) << " | " << spread(raw_same, 1e6) << " | " << fmt(t.median / raw_same.median)
         << " |\n";
    }
    if (sink == 42) std::puts("");
  }
  bench::summary("evaluator overhead ratio (hole objective with T^O against the same queries asked raw, worst density)",
                 worst_ratio, "", 1.3);

  md << "\nThe overhead above raw queries was the digitizing (building a Surface_mesh every evaluation) and, in M, "
        "a copy of the mesh into a soup for the quadrature weights; the direct path skips both, and what is left above "
        "the queries is evaluating the template at its samples. (The "
        "raw queries are in random order; the template's samples come in grid order, which makes each of their "
        "queries cheaper.)\n";

  std::ofstream(report_path) << md.str();
  std::cout << md.str();
  return 0;
}
