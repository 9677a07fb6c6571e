// ffit/cgal.h: entry points in CGAL's conventions, on kernels other than ffit's own, with the
// answers of ffit's own entry points.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iterator>
#include <limits>
#include <utility>
#include <vector>

#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/property_map.h>

#include "ffit/cgal.h"
#include "ffit/kernel/numeric.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/shapes.h"
#include "support.h"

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
    const double h = ffit::get<BumpParams>(r.candidates[0].parameters()).height;
    std::vector<Simple::Point_3> plain;
    for (const Pair& p : pairs) plain.push_back(p.first);
    cgal::deform_points_in_place(plain, *r.candidates[0].fitted, {Edit::scale("height", 0.5)});
    const Recognition lowered = cgal::recognize(plain);
    REQUIRE(lowered.type == TemplateType::bump);
    CHECK(ffit::get<BumpParams>(lowered.candidates[0].parameters()).height == Approx(0.5 * h).epsilon(0.03));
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
  const BumpParams fitted = ffit::get<BumpParams>(r.candidates[0].parameters());
  CHECK(fitted.height == Approx(0.7).epsilon(0.01));
  CHECK(fitted.radius_u == Approx(2.0).epsilon(0.01));
  CHECK(fitted.radius_v == Approx(1.4).epsilon(0.01));
  const Simple::Line_3 axis = cgal::axis_line<Simple>(*r.candidates[0].fitted);
  CHECK(std::abs(axis.to_vector().x()) / std::sqrt(axis.to_vector().squared_length()) > 0.999);
  CHECK(cgal::to_surface_mesh<Simple>(r.candidates[0].fitted->digitize(20).inner).number_of_faces() > 0);

  // the set-up alone is one controlled call too: its callback sees it end at 1, never going back
  std::vector<double> seen;
  const Region region = cgal::prepare_surface_region(mesh, CGAL::parameters::callback([&](double f) {
                                                       seen.push_back(f);
                                                       return true;
                                                     }));
  CHECK(region.points.size() > 1000);
  REQUIRE(!seen.empty());
  CHECK(seen.back() == 1);
  CHECK(std::is_sorted(seen.begin(), seen.end()));

  // a quad is refused, not dropped
  CGAL::Surface_mesh<Simple::Point_3> quad;
  const auto a = quad.add_vertex({0, 0, 0}), b = quad.add_vertex({1, 0, 0}), c = quad.add_vertex({1, 1, 0}),
             d = quad.add_vertex({0, 1, 0});
  quad.add_face(a, b, c, d);
  CHECK_THROWS_WITH(cgal::from_mesh(quad), Catch::StartsWith("the mesh: face 0 has 4 vertices"));
}

namespace {

// The scan as a Point_set_3 of the kernel's points, with its normals or without.
template <class K>
CGAL::Point_set_3<typename K::Point_3, typename K::Vector_3> point_set(const Geometry& g, bool normals) {
  CGAL::Point_set_3<typename K::Point_3, typename K::Vector_3> points;
  if (normals) points.add_normal_map();
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    const auto at = points.insert(typename K::Point_3(g.points[i].x(), g.points[i].y(), g.points[i].z()));
    if (normals) points.normal(*at) = typename K::Vector_3(g.normals[i].x(), g.normals[i].y(), g.normals[i].z());
  }
  return points;
}

// A callback that records what it sees.
struct Seen {
  std::vector<double> values;
  std::function<bool(double)> callback() {
    return [this](double f) {
      values.push_back(f);
      return true;
    };
  }
  // one sweep: from 0 to 1, never back
  bool one_sweep() const {
    if (values.size() < 2 || values.front() != 0 || values.back() != 1) return false;
    for (std::size_t i = 1; i < values.size(); ++i)
      if (values[i] < values[i - 1]) return false;
    return true;
  }
};

} // namespace

TEST_CASE("every entry point on a Point_set_3, with and without normals, with every named parameter", "[cgal]") {
  const Geometry g = scan(3000);
  const Recognition own = recognize(prepare_region(g));
  REQUIRE(own.type == TemplateType::bump);
  Geometry bare = g;
  bare.normals.clear();
  const Recognition own_bare = recognize(prepare_region(bare));
  REQUIRE(own_bare.type == TemplateType::bump);
  for (const bool normals : {false, true}) {
    INFO((normals ? "with normals" : "without normals"));
    auto points = point_set<Simple>(g, normals);
    const Eigen::VectorXd truth = (normals ? own : own_bare).candidates[0].fitted->parameters();
    CHECK(cgal::from_points(points).normals.size() == (normals ? g.points.size() : 0));
    CHECK(cgal::prepare_region(points).normals.size() == (normals ? g.points.size() : 0));
    CHECK(cgal::prepare_region(points, Engine::cgal).points.size() == g.points.size());
    // the named parameters: none, the point map, with the normal map (where there is one), the
    // callback alone and with the maps; each the same answer
    Seen seen[4];
    std::vector<Recognition> answers;
    answers.push_back(cgal::recognize(points));
    answers.push_back(cgal::recognize(points, CGAL::parameters::point_map(points.point_map())));
    answers.push_back(cgal::recognize(points, CGAL::parameters::callback(seen[0].callback())));
    answers.push_back(cgal::recognize(points, RecognizeOptions{},
                                      CGAL::parameters::point_map(points.point_map()).callback(seen[1].callback())));
    if (normals) {
      answers.push_back(
          cgal::recognize(points, CGAL::parameters::point_map(points.point_map()).normal_map(points.normal_map())));
      answers.push_back(
          cgal::recognize(points, CGAL::parameters::normal_map(points.normal_map()).callback(seen[2].callback())));
    } else {
      // a normal map the set does not have is refused, not read
      CHECK_THROWS_AS(cgal::recognize(points, CGAL::parameters::normal_map(points.normal_map())), InvalidArgument);
      CHECK_THROWS_AS(cgal::from_points(points, CGAL::parameters::normal_map(points.normal_map())), InvalidArgument);
    }
    for (const Recognition& r : answers) {
      REQUIRE(r.type == TemplateType::bump);
      CHECK(r.candidates[0].fitted->parameters() == truth);
    }
    for (int k = 0; k < (normals ? 3 : 2); ++k) CHECK(seen[k].one_sweep());
    // fit, with and without options and named parameters
    const FitResult a = cgal::fit(points, TemplateType::bump);
    const FitResult b =
        cgal::fit(points, TemplateType::bump, FitOptions{}, CGAL::parameters::callback(seen[3].callback()));
    CHECK(seen[3].one_sweep());
    CHECK(a.fitted->parameters() == b.fitted->parameters());
    CHECK(a.found);
    // the points it explains and the support, by index; the distances into a property of the set
    std::vector<std::size_t> explained, support;
    cgal::explained_points(points, a, std::back_inserter(explained));
    cgal::support_points(points, a, std::back_inserter(support));
    CHECK(explained.size() > 0.9 * static_cast<double>(g.points.size()));
    CHECK(support.size() < explained.size());
    CHECK(support.size() > 0.05 * static_cast<double>(g.points.size())); // (the bump's footprint: 8% of the patch)
    for (std::size_t i : support) CHECK(std::find(explained.begin(), explained.end(), i) != explained.end());
    const auto distance = cgal::add_distance_map(points, *a.fitted);
    std::vector<double> d;
    for (const auto i : points) d.push_back(distance[i]);
    CHECK(median(d) < 0.06); // (the noise is 0.03)
    CHECK(points.template property_map<double>("distance").second);
    // an edit in place through the set's own point map
    cgal::deform_points_in_place(points, *a.fitted, {Edit::scale("height", 0.5)});
    const Recognition lowered = cgal::recognize(points);
    REQUIRE(lowered.type == TemplateType::bump);
    CHECK(ffit::get<BumpParams>(lowered.candidates[0].parameters()).height ==
          Approx(0.5 * ffit::get<BumpParams>(a.parameters()).height).epsilon(0.03));
  }
}

TEST_CASE(
    "a track in CGAL's conventions: one sweep of progress, its edits and swept surface into any graph, every branch's "
    "path",
    "[cgal][extend]") {
  const std::vector<Vec3> c = helix_centerline(5, 6, 1, 400);
  ScanOptions so;
  so.points = 12000, so.noise = 0.01, so.seed = 4, so.with_normals = true;
  const Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 32), so);
  const auto points = point_set<Simple>(g, false);
  const Vec3 s = c[200] + any_perpendicular((c[201] - c[199]).normalized());
  Seen seen;
  const Track track =
      cgal::track_tube(points, Simple::Point_3(s.x(), s.y(), s.z()), CGAL::parameters::callback(seen.callback()));
  REQUIRE(track.steps.size() > 10);
  CHECK(seen.one_sweep());
  // the track's progress is spread over it, not a climb to a tenth and a jump to the end
  std::size_t middle = 0;
  for (double f : seen.values) middle += f > 0.3 && f < 0.9;
  CHECK(middle > 3);
  CHECK(cgal::branch_paths<Simple>(track).size() == std::max<std::size_t>(1, track.branches.size()));
  CHECK(cgal::branch_paths<Simple>(track)[0].size() == track.steps.size());
  CGAL::Surface_mesh<Simple::Point_3> swept;
  cgal::swept_surface(track, swept);
  CHECK(swept.number_of_faces() > 100);
  CHECK(CGAL::is_triangle_mesh(swept));
  // the tube made thicker in a mesh of its own, through the track: its wall's middle 1.5 times as far from the axis
  CGAL::Surface_mesh<Simple::Point_3> tube =
      cgal::to_surface_mesh<Simple>(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 32));
  std::vector<Simple::Point_3> before;
  for (const auto v : tube.vertices()) before.push_back(tube.point(v));
  cgal::deform_in_place(tube, track, {Edit::scale("radius", 1.5)});
  std::vector<double> ratio;
  std::size_t k = 0;
  for (const auto v : tube.vertices()) {
    const Vec3 p0 = cgal::internal::as_vec3(before[k++]), p1 = cgal::internal::as_vec3(tube.point(v));
    std::size_t nearest = 0;
    for (std::size_t i = 1; i < c.size(); ++i)
      if ((c[i] - p0).squaredNorm() < (c[nearest] - p0).squaredNorm()) nearest = i;
    if (nearest > 150 && nearest < 250) ratio.push_back((p1 - c[nearest]).norm() / (p0 - c[nearest]).norm());
  }
  REQUIRE(ratio.size() > 100);
  CHECK(median(ratio) == Approx(1.5).epsilon(0.03));
}

TEST_CASE("far-off and tiny scans: the library tracks, sweeps and edits in a frame of the data, as the tool does",
          "[cgal][extend][robustness]") {
  // the bundled figure-eight tube (radius 1) at 1e200 and 1e-200, and 1e10 radii off the origin
  // at 1e150: ffit::track_tube on its points and ffit::cgal::track_tube give the same track, the
  // unit tube's scaled; its swept surface and a thicker tube come back in the data's coordinates
  const Geometry tube = read_geometry(test::data_file("samples/figure-eight-tube.off"));
  const Track unit = track_tube(tube.points, Vec3(17, 0, 0));
  REQUIRE(unit.stopped_because == TrackStop::closed_loop);
  const Mesh unit_swept = swept_surface(unit);
  const auto to_unit_swept = mesh_distance(to_geometry(unit_swept));
  // (at 1e150, the radius 1e140: the data hold 1e-6 of a radius, and the answers as much)
  for (const auto& [s, o] : {std::pair<double, double>{1e200, 0}, {1e-200, 0}, {1e140, 1e150}}) {
    INFO("scale " << s << ", offset " << o);
    const double tolerance = o == 0 ? 1e-6 : 1e-4;
    std::vector<Point> points;
    std::vector<Simple::Point_3> range;
    for (const Point& p : tube.points) {
      points.emplace_back(o + p.x() * s, o + p.y() * s, o + p.z() * s);
      range.emplace_back(points.back().x(), points.back().y(), points.back().z());
    }
    const Vec3 start = Vec3::Constant(o) + s * Vec3(17, 0, 0);
    const Track t = track_tube(points, start);
    const Track c = cgal::track_tube(range, Simple::Point_3(start.x(), start.y(), start.z()));
    REQUIRE(t.steps.size() == unit.steps.size());
    REQUIRE(c.steps.size() == t.steps.size());
    CHECK(t.stopped_because == TrackStop::closed_loop);
    for (std::size_t i = 0; i < t.steps.size(); ++i) {
      CHECK((t.steps[i].center - c.steps[i].center).norm() == 0);
      CHECK(t.steps[i].value("radius") / s == Approx(unit.steps[i].value("radius")).epsilon(tolerance));
      CHECK(((t.steps[i].center - Vec3::Constant(o)) / s - unit.steps[i].center).norm() < tolerance);
    }
    // the swept surface: the unit tube's (each vertex within the facets' sagitta of it, around and
    // along the path: 2% of a radius; where a section's seam lies may differ)
    const Mesh swept = swept_surface(t);
    REQUIRE(swept.number_of_faces() == unit_swept.number_of_faces());
    double worst = 0;
    for (const auto v : swept.vertices())
      worst = std::max(worst, to_unit_swept->distance(to_eigen(swept.point(v)) / s - Vec3::Constant(o / s)));
    CHECK(worst < 0.02);
    // 1.5 times as thick: the wall's points 1.5 radii from the path, in the data's coordinates
    std::vector<Vec3> at;
    for (const Point& p : points) at.push_back(to_eigen(p));
    const std::vector<Vec3> moved = deform(at, t, {Edit::scale("radius", 1.5)});
    std::size_t near = 0, checked = 0;
    for (std::size_t i = 0; i < moved.size(); i += 97) {
      const Vec3 p = (moved[i] - Vec3::Constant(o)) / s;
      REQUIRE(p.allFinite());
      double nearest = std::numeric_limits<double>::infinity();
      for (const TrackStep& step : unit.steps) nearest = std::min(nearest, (p - step.center).norm());
      ++checked, near += std::abs(nearest - 1.5) < 0.2;
    }
    CHECK(near > checked * 3 / 4);
  }
}

TEST_CASE("detect on a Point_set_3: the bump, its points labelled in the range's order, the callback obeyed",
          "[cgal]") {
  const Geometry g = scan(6000);
  const auto points = point_set<Simple>(g, false);
  double last = 0;
  const Detection d = cgal::detect(points, CGAL::parameters::callback([&](double done) {
                                     last = done;
                                     return true;
                                   }));
  REQUIRE(d.features.size() == 1);
  CHECK(d.features[0].type == TemplateType::bump);
  CHECK(d.features[0].fit.fitted->parameters()[6] == Approx(1.0).epsilon(0.05));
  CHECK(d.labels.size() == points.size());
  CHECK(last == 1.0);
  CHECK_THROWS_AS(cgal::detect(points, CGAL::parameters::callback([](double) { return false; })), Interrupted);
}
