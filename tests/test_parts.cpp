// Real mechanical parts with holes: CGAL's coupling (`couplingdown.off`, a
// thick disc with nine through-holes, CC0) and VTK's pipe fixture (`42400-IDGH.stl`, flanges
// with bolt holes, Apache-2.0), both CAD meshes: large flat triangles, vertices only on edges
// and rims, so the region is their surface cut to it and sampled by area (`region_of`).
//
// The truth is the meshes' own: each rim below is a loop of sharp edges (dihedral angle beyond
// 20 degrees) whose vertices lie on a circle to 1e-6 (the circle through them: its center and
// radius). A coupling's bolt hole is a bore of radius 0.0629 under a 45-degree chamfer that
// meets the bottom face at radius 0.0708 (so the chamfer is 0.0079); the large hole a bore of
// 0.1258 under one that meets it at 0.1336; the hole at (-0.4182, 0) narrows to a bore of 0.0346
// that meets the top face square; the hub's bore (0.0818) meets its top square; four holes of
// 0.0220 about the hub pass square through a web from z -0.0252 to 0.0283 (their vertices on
// both faces lie 0.0220 from their axes). The fixture's
// bolt holes are 22-gons of circumradius 0.1929 through flanges 0.375 thick. A polygon's rim
// holds the largest ellipse its samples leave empty near its apothem (a 24-gon's is 0.9914 of
// the circumradius, a 14-gon's 0.9749): the radii are checked within 2% of the mean of the two.
//
// Each hole in spheres of 1.5 and 2 rims' radius about its rim's center, and the bolt holes in
// a box as a user would draw one; such regions hold other faces of the part (the bore's far
// wall, the flange's rim and its chamfers, the narrower continuation of a bore): up to half the
// points lie off the hole, which a mesh's region reports (`other_surfaces`) rather than refuses.
// Negative and other controls: the coupling's flat bottom face away from the holes (`none`) and
// the edge of a raised part of its top face (a `step` of 0.0252: that part's top at z 0.1824 by
// its vertices, the flange's at 0.1572).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "ffit/fitting/fit.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "support.h"

using namespace ffit;

namespace {

struct PartCase {
  const char* file;
  std::string roi;
  std::string truth;           // "hole", "none", "step"
  Vec3 center = Vec3::Zero();  // a hole's rim's center
  double rim = 0, chamfer = 0; // the rim's radius (circumradius), the chamfer (0: a square rim)
  int sides = 0;               // the rim's polygon
  double height = 0;           // a step's
  // the radius the rim is checked against: the mean of the polygon's circumradius and apothem
  double polygon_radius() const { return rim * (1 + std::cos(M_PI / sides)) / 2; }
};

std::string sphere(const Vec3& c, double r) {
  char text[160];
  std::snprintf(text, sizeof text, "sphere:%.6g,%.6g,%.6g,%.6g", c.x(), c.y(), c.z(), r);
  return text;
}

std::vector<PartCase> part_cases() {
  std::vector<PartCase> out;
  const auto hole = [&](const char* file, const Vec3& c, double rim, double chamfer, int sides) {
    for (double k : {1.5, 2.0}) out.push_back({file, sphere(c, k * rim), "hole", c, rim, chamfer, sides});
  };
  const char* coupling = "cgal/couplingdown.off";
  for (const Vec3& c : {Vec3(0, 0.4182, -0.1824), Vec3(0, -0.4182, -0.1824), Vec3(-0.4182, 0, -0.1824)})
    hole(coupling, c, 0.0708, 0.0079, 24);
  // the bolt holes in boxes: across the flange, out past its rim, up into the bore
  out.push_back({coupling, "box:-0.1,0.33,-0.2,0.1,0.5,-0.165", "hole", Vec3(0, 0.4182, -0.1824), 0.0708, 0.0079, 24});
  out.push_back(
      {coupling, "box:-0.1,-0.5,-0.2,0.1,-0.33,-0.165", "hole", Vec3(0, -0.4182, -0.1824), 0.0708, 0.0079, 24});
  out.push_back(
      {coupling, "box:-0.5,-0.1,-0.2,-0.33,0.1,-0.165", "hole", Vec3(-0.4182, 0, -0.1824), 0.0708, 0.0079, 24});
  hole(coupling, Vec3(0.3459, 0, -0.1824), 0.1336, 0.0078, 32);
  hole(coupling, Vec3(-0.4182, 0, 0.1572), 0.0346, 0, 18);
  hole(coupling, Vec3(-0.0660, 0, 0.0535), 0.0818, 0, 26);
  // the four small holes about the hub, from both faces of the web they pass through
  for (const Vec3& c : {Vec3(0.0975, 0, 0), Vec3(-0.2296, 0, 0), Vec3(-0.0660, 0.1635, 0), Vec3(-0.0660, -0.1635, 0)})
    for (double z : {0.0283, -0.0252}) hole(coupling, Vec3(c.x(), c.y(), z), 0.0220, 0, 14);
  const char* fixture = "vtk-data/42400-IDGH.stl";
  for (const Vec3& c :
       {Vec3(124.0759, 89.7959, 226.4310), Vec3(126.8681, 89.1993, 226.4310), Vec3(128.1737, 90.9861, 226.4310),
        Vec3(127.4521, 82.3002, 226.0560), Vec3(129.9091, 84.0539, 226.0560), Vec3(130.8521, 81.2407, 226.0560)})
    hole(fixture, c, 0.1929, 0, 22);
  for (double r : {0.05, 0.08}) out.push_back({coupling, sphere(Vec3(0.2, -0.35, -0.1824), r), "none"});
  for (const Vec3& c : {Vec3(0.2, 0.35, 0.1572), Vec3(-0.2, -0.33, 0.1572)})
    out.push_back({coupling, sphere(c, 0.05), "step", Vec3::Zero(), 0, 0, 0, 0.0252});
  return out;
}

} // namespace

TEST_CASE("holes in real mechanical parts are found and measured: CGAL's coupling, VTK's pipe fixture",
          "[fitting][data][parts]") {
  std::map<std::string, Geometry> meshes;
  std::map<std::string, std::map<std::string, int>> confusion;
  const std::vector<PartCase> cases = part_cases();
  const std::size_t every = test::suite_every();
  int run = 0;
  for (std::size_t index = 0; index < cases.size(); ++index) {
    if (index % every) continue;
    const PartCase& c = cases[index];
    if (!meshes.count(c.file)) meshes[c.file] = read_geometry(test::data_file(c.file));
    const Geometry& mesh = meshes[c.file];
    RegionSampling how;
    Geometry surface;
    const Geometry samples = region_of(mesh, Roi::parse(c.roi), c.file, 20000, &how, &surface);
    const Region region = prepare_region(samples, c.file, Engine::cgal, &surface);
    const Recognition rec = recognize(region);
    const std::string got = to_string(rec.type);
    confusion[c.truth][got]++;
    ++run;
    INFO(c.file << " " << c.roi << ": " << region.points.size() << " points, recognized " << got);
    CHECK(got == c.truth);
    const FitResult* fit = nullptr;
    for (const FitResult& r : rec.candidates)
      if (to_string(r.type) == c.truth) fit = &r;
    if (c.truth == "hole") {
      REQUIRE(fit);
      const HoleParams& h = dynamic_cast<const HoleTemplate&>(*fit->fitted).params;
      const Vec3 n = h.pose.normal();
      const Vec3 off = h.pose.center - c.center;
      const double bore = std::sqrt(h.radius_u * h.radius_v) - h.chamfer;
      std::printf(
          "%-24s %-44s %-5s rim %.4f %.4f (%.4f) chamfer %.4f (%.4f) bore %.4f (%.4f) depth %.4f center off %.1e "
          "strays %.0f%%\n",
          c.file, c.roi.c_str(), got.c_str(), h.radius_u, h.radius_v, c.rim, h.chamfer, c.chamfer, bore,
          c.rim - c.chamfer, h.depth, off.norm(), 100 * fit->score.contamination);
      INFO("rim " << h.radius_u << " x " << h.radius_v << ", chamfer " << h.chamfer << ", depth " << h.depth
                  << ", center " << h.pose.center.transpose() << ", normal " << n.transpose());
      CHECK(std::abs(n.z()) > std::cos(M_PI / 180));
      CHECK((off - off.dot(n) * n).norm() < 0.02 * c.rim);
      CHECK(std::abs(off.dot(n)) < 0.02 * c.rim);
      CHECK(std::abs(h.radius_u / c.polygon_radius() - 1) < 0.02);
      CHECK(std::abs(h.radius_v / c.polygon_radius() - 1) < 0.02);
      if (c.chamfer > 0) {
        CHECK(std::abs(h.chamfer / c.chamfer - 1) < 0.1);
        CHECK(std::abs(bore / (c.polygon_radius() - c.chamfer) - 1) < 0.02);
      } else {
        CHECK(h.chamfer <= 0.02 * c.rim);
      }
    } else if (c.truth == "step" && fit) {
      const StepParams& s = dynamic_cast<const StepTemplate&>(*fit->fitted).params;
      std::printf("%-24s %-44s %-5s height %.4f (%.4f)\n", c.file, c.roi.c_str(), got.c_str(), s.height, c.height);
      CHECK(std::abs(std::abs(s.height) / c.height - 1) < 0.02);
    } else {
      std::printf("%-24s %-44s %-5s\n", c.file, c.roi.c_str(), got.c_str());
    }
  }
  CHECK(run == static_cast<int>((cases.size() + every - 1) / every));
  test::print_confusion("Confusion matrix on real parts", confusion);
}

// The chamfer on generated holes: an elliptic and a round hole through a plate 2 thick, each
// with chamfers of 0.4 and 0.8, at two tilts, noise from 0.02% to 0.5% of the 16 x 16 patch, one
// with 5% stray points, and the same holes with square rims (no chamfer measured); bare point
// sets, so that the normal's sign is the hole's to choose (its wall below the plate).
TEST_CASE("a chamfered hole's rim, chamfer and bore are recovered on generated plates", "[fitting][hole][chamfer]") {
  int index = 0;
  const std::size_t every = test::suite_every();
  for (const auto& [a, b] : {std::pair{3.0, 2.0}, std::pair{2.5, 2.5}})
    for (double chamfer : {0.4, 0.8, 0.0})
      for (int pose_index = 0; pose_index < 2; ++pose_index)
        for (double noise : {0.0032, 0.04, 0.08}) {
          // a chamfer of 0.4 at noise 0.08 (five noise levels across the bevel) is not measured
          // (docs/how-it-works.md, "Holes in real parts": the rim then comes out inside the bevel and a bump can win);
          // twice as wide, it is
          if (chamfer == 0.4 && noise == 0.08) continue;
          if (index++ % every) continue;
          HoleParams p;
          p.pose = pose_index == 0 ? Pose::from_axes(Vec3(0, 0, 0), Vec3(0, 0, 1), Vec3(1, 0, 0))
                                   : Pose::from_axes(Vec3(3, -2, 1), Vec3(0.3, -0.2, 1).normalized(), Vec3(1, 0.6, 0));
          p.radius_u = a, p.radius_v = b, p.depth = 2, p.chamfer = chamfer;
          Patch patch;
          patch.center = p.pose.center, patch.reference = p.pose.axis(), patch.length_x = patch.length_y = 16;
          ScanOptions o;
          o.points = 20000, o.noise = noise, o.seed = static_cast<unsigned>(index), o.with_normals = false;
          o.outlier_fraction = noise == 0.04 && pose_index == 1 ? 0.05 : 0.0;
          const Region region = prepare_region(sample_template(HoleTemplate(p, patch), o));
          const Recognition rec = recognize(region);
          const FitResult* fit = nullptr;
          for (const FitResult& r : rec.candidates)
            if (r.type == TemplateType::hole) fit = &r;
          REQUIRE(fit);
          const HoleParams& h = dynamic_cast<const HoleTemplate&>(*fit->fitted).params;
          std::printf(
              "hole %.1f x %.1f chamfer %.1f pose %d noise %.4f%s: %-5s rim %.4f x %.4f chamfer %.4f depth %.4f\n", a,
              b, chamfer, pose_index, noise, o.outlier_fraction > 0 ? " +5% strays" : "", to_string(rec.type).c_str(),
              h.radius_u, h.radius_v, h.chamfer, h.depth);
          INFO("hole " << a << " x " << b << ", chamfer " << chamfer << ", pose " << pose_index << ", noise " << noise
                       << ": rim " << h.radius_u << " x " << h.radius_v << ", chamfer " << h.chamfer << ", depth "
                       << h.depth);
          // degraded: stray points, or noise of 0.25% of the patch and more (a wall's top strip
          // then narrows a square rim: 2.8% at worst, docs/limitations.md)
          const bool degraded = o.outlier_fraction > 0 || noise >= 0.04;
          const double tol = degraded ? 0.05 : 0.02;
          CHECK(to_string(rec.type) == "hole");
          CHECK(std::abs(h.radius_u / a - 1) < tol);
          CHECK(std::abs(h.radius_v / b - 1) < tol);
          if (chamfer > 0)
            CHECK(std::abs(h.chamfer - chamfer) < 0.1 * chamfer + 2 * noise);
          else
            CHECK(h.chamfer <= 0.02 * b);
          CHECK(std::abs(h.depth / p.depth - 1) < 2.5 * tol);
        }
}
