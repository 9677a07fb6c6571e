// ffit/cgal.h: entry points in CGAL's conventions, on kernels other than ffit's own, with the
// answers of ffit's own entry points.
#include <catch2/catch.hpp>

#include <cmath>
#include <utility>
#include <vector>

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>

#include "ffit/cgal.h"
#include "ffit/templates/shapes.h"

using namespace ffit;

namespace {

using Exact = CGAL::Exact_predicates_exact_constructions_kernel;
using Simple = CGAL::Simple_cartesian<double>;

// A tilted bump's scan with normals (noise 0.03 on a 12 x 12 patch).
Geometry scan(std::size_t points) {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3(0.2, -0.1, 0.3), Vec3(0.1, -0.2, 1).normalized(), Vec3(1, 0.2, 0));
  p.height = 1.0, p.radius_u = 2.4, p.radius_v = 1.5;
  Patch patch;
  patch.length_x = patch.length_y = 12;
  ScanOptions so;
  so.points = points, so.noise = 0.03, so.seed = 21;
  return sample_template(BumpTemplate(p, patch), so, 60);
}

} // namespace

TEST_CASE("a point range with property maps, on any kernel, gives ffit's own answer", "[cgal]") {
  const Geometry g = scan(3000);
  const Recognition own = recognize(prepare_region(g));
  REQUIRE(own.type == TemplateType::bump);
  const Eigen::VectorXd truth = own.candidates[0].fitted->parameters();

  SECTION("a Point_set_3 of exact points with normals, its maps found by themselves") {
    CGAL::Point_set_3<Exact::Point_3, Exact::Vector_3> points;
    points.add_normal_map();
    for (std::size_t i = 0; i < g.points.size(); ++i)
      points.insert(Exact::Point_3(g.points[i].x(), g.points[i].y(), g.points[i].z()),
                    Exact::Vector_3(g.normals[i].x(), g.normals[i].y(), g.normals[i].z()));
    const Recognition r = cgal::recognize(points);
    REQUIRE(r.type == TemplateType::bump);
    CHECK(r.candidates[0].fitted->parameters() == truth); // (the same doubles, converted once)
    const Exact::Plane_3 base = cgal::base_plane<Exact>(*r.candidates[0].fitted);
    CHECK(CGAL::to_double(base.orthogonal_vector() * Exact::Vector_3(0.1, -0.2, 1)) > 0.99 * std::sqrt(1.05));
  }

  SECTION("a vector of (point, normal) pairs through CGAL's pair maps") {
    std::vector<std::pair<Simple::Point_3, Simple::Vector_3>> pairs;
    for (std::size_t i = 0; i < g.points.size(); ++i)
      pairs.emplace_back(Simple::Point_3(g.points[i].x(), g.points[i].y(), g.points[i].z()),
                         Simple::Vector_3(g.normals[i].x(), g.normals[i].y(), g.normals[i].z()));
    using Pair = std::pair<Simple::Point_3, Simple::Vector_3>;
    bool called = false;
    const Recognition r = cgal::recognize(pairs, CGAL::parameters::point_map(CGAL::First_of_pair_property_map<Pair>())
                                                     .normal_map(CGAL::Second_of_pair_property_map<Pair>())
                                                     .callback([&](double) { return called = true; }));
    CHECK(called);
    REQUIRE(r.type == TemplateType::bump);
    CHECK(r.candidates[0].fitted->parameters() == truth);
    // a bump lowered in the range itself, through its writable point map
    const double h = std::get<BumpParams>(r.candidates[0].parameters()).height;
    std::vector<Simple::Point_3> plain;
    for (const Pair& p : pairs) plain.push_back(p.first);
    cgal::deform_points_in_place(plain, *r.candidates[0].fitted, {Edit::scale("height", 0.5)});
    const Recognition lowered = cgal::recognize(plain);
    REQUIRE(lowered.type == TemplateType::bump);
    CHECK(std::get<BumpParams>(lowered.candidates[0].parameters()).height == Approx(0.5 * h).epsilon(0.03));
  }

  SECTION("a NaN in a range is refused as a file's would be") {
    std::vector<Simple::Point_3> bad;
    for (const Point& p : g.points) bad.emplace_back(p.x(), p.y(), p.z());
    bad[5] = Simple::Point_3(0, std::nan(""), 0);
    CHECK_THROWS_WITH(cgal::recognize(bad), "the point range: point 5 has a non-finite coordinate (NaN or Inf)");
  }
}

TEST_CASE("a FaceGraph of another kernel: recognized, its faces checked, results back as its types", "[cgal]") {
  BumpParams p;
  p.height = 0.7, p.radius_u = 2.0, p.radius_v = 1.4;
  Patch patch;
  patch.length_x = patch.length_y = 10;
  CGAL::Surface_mesh<Simple::Point_3> mesh = cgal::inner_surface<Simple>(BumpTemplate(p, patch), 70);
  const Recognition r = cgal::recognize_surface(mesh);
  REQUIRE(r.type == TemplateType::bump);
  const BumpParams fitted = std::get<BumpParams>(r.candidates[0].parameters());
  CHECK(fitted.height == Approx(0.7).epsilon(0.01));
  CHECK(fitted.radius_u == Approx(2.0).epsilon(0.01));
  CHECK(fitted.radius_v == Approx(1.4).epsilon(0.01));
  const Simple::Line_3 axis = cgal::axis_line<Simple>(*r.candidates[0].fitted);
  CHECK(std::abs(axis.to_vector().x()) / std::sqrt(axis.to_vector().squared_length()) > 0.999);
  CHECK(cgal::to_surface_mesh<Simple>(r.candidates[0].fitted->digitize(20).inner).number_of_faces() > 0);

  // a quad is refused, not dropped
  CGAL::Surface_mesh<Simple::Point_3> quad;
  const auto a = quad.add_vertex({0, 0, 0}), b = quad.add_vertex({1, 0, 0}), c = quad.add_vertex({1, 1, 0}), d = quad.add_vertex({0, 1, 0});
  quad.add_face(a, b, c, d);
  CHECK_THROWS_WITH(cgal::from_mesh(quad), Catch::StartsWith("the mesh: face 0 has 4 vertices"));
}
