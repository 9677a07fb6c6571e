// distance/: M(A, B) against analytic values, both back ends through the same checks, sigma,
// Hausdorff, and a real mesh against a perturbed copy of itself.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "ffit/distance/distance.h"
#include "ffit/distance/embree.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/templates.h"
#include "support.h"

using namespace ffit;

TEST_CASE("a plane against the same plane offset by d gives M = d", "[distance][analytic]") {
  const double d = 0.37;
  const Geometry A = test::plane_grid(21, 4.0);
  SECTION("mesh back end") {
    // B larger than A, so that every point of A has its foot on B
    const MeshDistance B(test::plane_grid(3, 6.0, d));
    for (Quadrature rule : {Quadrature::vertices, Quadrature::midpoints})
      CHECK(mdhd(A, B, MdhdOptions{rule}) == Approx(d).epsilon(1e-3));
  }
  SECTION("point-set back end") {
    const Geometry dense = test::plane_grid(301, 6.0, d); // spacing 0.02 << d
    const PointSetDistance B(dense.points);
    CHECK(mdhd(A, B) == Approx(d).epsilon(1e-3));
  }
  SECTION("with a cap every distance counts at most the cap") {
    const MeshDistance B(test::plane_grid(3, 6.0, d));
    CHECK(mdhd(A, B, MdhdOptions{Quadrature::vertices, 0.1}) == Approx(0.1));
  }
}

TEST_CASE("a sphere of radius r against concentric points at r + d gives d", "[distance][analytic]") {
  const double r = 2.0, d = 0.25;
  const Geometry sphere = test::sphere_mesh(90, 180, r);
  const Geometry shell = test::sphere_points(200000, r + d);
  // the mesh's vertices are on the sphere: their distance to the shell is d plus the shell's
  // sampling error (spacing ~0.02)
  CHECK(mdhd(sphere, shell) == Approx(d).epsilon(0.01));
  // the shell's points to the faceted sphere: d plus the facets' sagitta (~ r (1 - cos(pi/180)))
  CHECK(mdhd(shell, sphere) == Approx(d).epsilon(0.01));
  CHECK(hausdorff(sphere, shell) == Approx(d).epsilon(0.05));
}

TEST_CASE("a template against points sampled from itself: M small, and falling with density", "[distance]") {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3(0.5, 0.2, 0), Vec3(0.1, 0, 1).normalized(), Vec3(1, 0.3, 0));
  p.height = 1.2, p.radius_u = 2.5, p.radius_v = 1.5;
  Patch patch;
  patch.center = Vec3::Zero(), patch.length_x = 10, patch.length_y = 10;
  const BumpTemplate bump(p, patch);
  const Mesh T = bump.digitize(30).inner;
  double previous = 1e300;
  for (std::size_t n : {4000, 16000, 64000, 256000}) {
    ScanOptions o;
    o.points = n;
    o.seed = 3;
    const Geometry R = sample_template(bump, o);
    const double m = mdhd(T, PointSetDistance(R.points));
    INFO(n << " points: M = " << m);
    CHECK(m < 0.01 * 10);      // below 1% of the patch size
    CHECK(m < 0.8 * previous); // falls (about as 1/sqrt(n): the nearest sample's distance)
    previous = m;
  }
}

TEST_CASE("the point-set and mesh back ends agree within the sampling spacing", "[distance]") {
  RidgeParams p;
  p.pose = Pose::from_axes(Vec3::Zero(), Vec3::UnitZ(), Vec3(1, 1, 0));
  p.height = 0.8, p.half_width = 1.2;
  Patch patch;
  patch.length_x = 6, patch.length_y = 6;
  const RidgeTemplate ridge(p, patch);
  const Geometry B = to_geometry(ridge.digitize(120).inner); // spacing 6/119 ~ 0.05
  const double spacing = 6.0 / 119;
  ScanOptions o;
  o.points = 3000, o.noise = 0.1, o.seed = 11;
  const Geometry A = sample_template(ridge, o);
  const double by_mesh = mdhd(A, MeshDistance(B));
  const double by_points = mdhd(A, PointSetDistance(B.points));
  INFO("mesh " << by_mesh << " points " << by_points);
  CHECK(by_points >= by_mesh - 1e-12); // the nearest vertex is never nearer than the surface
  CHECK(by_points - by_mesh < spacing);
  // the mean distance of Gaussian noise along the normal: sigma * sqrt(2 / pi)
  CHECK(by_mesh == Approx(0.1 * std::sqrt(2 / M_PI)).epsilon(0.05));
}

TEST_CASE("the evaluator builds its tree once and answers many evaluations", "[distance]") {
  const Geometry R = test::plane_grid(50, 10.0);
  const MeshDistance field(R);
  const Geometry A = test::plane_grid(10, 5.0, 0.5);
  const QuadratureRule rule = quadrature(A);
  for (int i = 0; i < 20; ++i) CHECK(mdhd(rule, field) == Approx(0.5));
  CHECK(field.queries() == 20 * rule.points.size());
  std::vector<Closest> closest;
  mdhd(rule, field, 1e9, &closest);
  REQUIRE(closest.size() == rule.points.size());
  for (std::size_t i = 0; i < closest.size(); ++i) {
    CHECK(closest[i].distance == Approx(0.5));
    CHECK((closest[i].point - (rule.points[i] - Vec3(0, 0, 0.5))).norm() < 1e-9);
    CHECK(closest[i].index < R.faces.size());
  }
}

TEST_CASE("quadrature weights are areas", "[distance]") {
  const Geometry A = test::plane_grid(7, 3.0);
  CHECK(quadrature(A, Quadrature::vertices).total_weight() == Approx(9.0));
  CHECK(quadrature(A, Quadrature::midpoints).total_weight() == Approx(9.0));
  // edges counted once: 6*7*2 axis edges + 36 diagonals
  CHECK(quadrature(A, Quadrature::midpoints).points.size() == 6 * 7 * 2 + 36);
  Geometry points;
  points.points = {Point(0, 0, 0), Point(1, 0, 0)};
  CHECK(quadrature(points).total_weight() == 2.0);
}

TEST_CASE("sigma is sqrt(sum d^2 / (n - 1))", "[distance]") {
  CHECK(sigma(std::vector<double>{3, 4}) == Approx(5.0));
  CHECK(sigma(std::vector<double>{1, 1, 1, 1, 1}) == Approx(std::sqrt(5.0 / 4)));
  CHECK_THROWS(sigma(std::vector<double>{1}));
  // exact sigma of points at height 0.2 over a template mesh
  Geometry region = test::plane_grid(10, 2.0, 0.2);
  const Mesh plate = to_mesh(test::plane_grid(4, 4.0));
  CHECK(sigma(region.points, plate) == Approx(0.2 * std::sqrt(100.0 / 99)));
}

TEST_CASE("Hausdorff distance sees the worst point, M the mean", "[distance]") {
  Geometry A = test::plane_grid(11, 2.0);
  Geometry B = test::plane_grid(11, 2.0, 0.1);
  CHECK(hausdorff(A, B) == Approx(0.1).epsilon(1e-6));
  B.points.push_back(Point(0, 0, 3)); // an outlier (an isolated vertex)
  CHECK(hausdorff(A, B) == Approx(3.0).epsilon(1e-6));
  // faces are sampled: against its own three vertices, a triangle's farthest point is its
  // circumcenter (0, -0.25), at 1.25 from every vertex
  Geometry big;
  big.points = {Point(-1, -1, 0), Point(1, -1, 0), Point(0, 1, 0)};
  big.faces = {{0, 1, 2}};
  Geometry corners;
  corners.points = big.points;
  CHECK(hausdorff(big, corners, 0.01) == Approx(1.25).margin(0.01));
  CHECK(hausdorff(big, corners, 0.01) <= 1.25);
  CHECK(directed_hausdorff(corners, MeshDistance(big), 0.01) == 0);
}

TEST_CASE("a real mesh against a perturbed copy of itself", "[distance][data]") {
  const Geometry knot = read_geometry(test::data_file("cgal/knot.off"));
  const double diag = bounding_diagonal(knot.points);
  const double delta = 1e-3 * diag;
  Geometry moved = knot;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> sign(0, 1);
  std::size_t outward = 0;
  for (std::size_t i = 0; i < moved.points.size(); ++i) {
    // every vertex moves by delta along its normal, outwards or inwards at random
    const double s = sign(rng) < 0.5 ? -1 : 1;
    outward += s > 0;
    moved.points[i] = moved.points[i] + s * delta * knot.normals[i];
  }
  const double m_ab = mdhd(knot, moved), m_ba = mdhd(moved, knot);
  INFO("delta " << delta << " M(knot, moved) " << m_ab << " M(moved, knot) " << m_ba);
  // a vertex moved by delta along its normal is at most delta from the original surface, and
  // not much less (the knot's tube radius is ~50 delta)
  CHECK(m_ba <= delta * 1.0001);
  CHECK(m_ba >= 0.5 * delta);
  CHECK(m_ab <= delta * 1.0001);
  CHECK(m_ab >= 0.5 * delta);
  CHECK(hausdorff(knot, moved) == Approx(delta).epsilon(0.05));
  CHECK(outward > 900);
}

TEST_CASE("the Embree back end answers as the CGAL AABB tree does, far from the origin too", "[distance][embree]") {
  Geometry mesh = read_geometry(test::data_file("cgal/three_peaks.off"));
  if (!EmbreeMeshDistance::available()) {
    // built without FFIT_WITH_EMBREE: the back end says so rather than answering
    CHECK_THROWS_AS(EmbreeMeshDistance(mesh), InvalidArgument);
    return;
  }
  for (const double offset : {0.0, 1e7}) {
    CAPTURE(offset);
    for (Point& p : mesh.points) p = p + Vector(offset, -offset, 0.5 * offset);
    const MeshDistance cgal(mesh);
    const EmbreeMeshDistance embree(mesh);
    CHECK(embree.face_count() == cgal.face_count());
    Vec3 lo = to_eigen(mesh.points[0]), hi = lo;
    for (const Point& p : mesh.points) lo = lo.cwiseMin(to_eigen(p)), hi = hi.cwiseMax(to_eigen(p));
    const double size = (hi - lo).norm();
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-0.2, 1.2);
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      // near the surface (a vertex moved a little) and anywhere in the box
      const Vec3 q =
          i % 2 ? to_eigen(mesh.points[rng() % mesh.points.size()]) + 0.01 * size * Vec3(u(rng), u(rng), u(rng))
                : Vec3(lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
      const Closest a = cgal.closest(q), b = embree.closest(q);
      worst = std::max(worst, std::abs(a.distance - b.distance));
      CHECK(std::abs((b.point - q).norm() - b.distance) <= 1e-9 * size);
    }
    CHECK(worst <= 1e-6 * size);
    for (Point& p : mesh.points) p = p - Vector(offset, -offset, 0.5 * offset);
  }
}
