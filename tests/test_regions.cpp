// Recognition that does not depend on how the region was drawn. One generated feature on a plate
// eight times its footprint (a bump's or hole's major radius, a ridge's or step's half-width), at
// a random pose and size, and regions drawn by a rule: spheres and axis-aligned boxes of 1.5, 2
// and 3 times the footprint, centred on the feature or shifted by a third of it. On point sets and
// on meshes (the template's surface as a CAD mesh: a walled hole's plate has its far side). In
// each region the type recognized, and the intrinsic parameters against the truth (within 3
// standard errors or 1% of the footprint); the confusion matrix per rule printed, and the regions
// that go wrong (FFIT_REGIONS_DUMP=DIR writes their scans there).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>

#include "ffit/fitting/fit.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "support.h"

using namespace ffit;
using ffit::test::square_patch;

namespace {

struct Scene {
  std::string name;
  std::string type;                       // the recognition expected
  std::unique_ptr<FeatureTemplate> truth; // in the canonical form a fit reports
  double footprint = 1;
  double noise = 0; // of the point set
  Geometry points;  // the scan as a point set
  Geometry mesh;    // the scan as a mesh (no noise)
};

// `a` and `b` in one mesh, `b`'s faces turned over (a plate's far side faces away from its top).
Geometry merged_turned(Geometry a, const Geometry& b) {
  const auto base = static_cast<std::uint32_t>(a.points.size());
  a.points.insert(a.points.end(), b.points.begin(), b.points.end());
  a.normals.clear();
  for (auto f : b.faces) a.faces.push_back({f[0] + base, f[2] + base, f[1] + base});
  return a;
}

// The template's surface as a CAD part's mesh would hold it: faces large against the region's
// samples (a region of it is sampled by area), fine enough that the feature's shape is the
// template's within 0.2% of its footprint.
Geometry mesh_of(const FeatureTemplate& t) { return to_geometry(t.digitize(40).inner); }

// The kinds of scene: a feature and its type, made at a pose and a footprint f.
const std::vector<std::string> kScenes = {"bump",      "cavity", "ridge",       "groove",         "step up",
                                          "step down", "hole",   "walled hole", "bump on a pipe", "hole in a pipe"};

Scene make_scene(const std::string& what, std::mt19937& rng, double noise_share) {
  std::uniform_real_distribution<double> u(0, 1);
  const double f = std::pow(10.0, u(rng)); // footprints over a 10x range
  const double tilt = 30 * M_PI / 180 * u(rng), az = 2 * M_PI * u(rng), spin = 2 * M_PI * u(rng);
  const Vec3 n(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
  const Vec3 e = any_perpendicular(n);
  const Vec3 axis = std::cos(spin) * e + std::sin(spin) * n.cross(e);
  const Vec3 center = 20 * f * Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5);
  const Pose pose = Pose::from_axes(center, n, axis);
  const Patch patch = square_patch(pose, 8 * f);
  Scene s;
  s.name = what;
  s.footprint = f;
  s.noise = noise_share * f;
  const double aspect = 1 + 0.6 * u(rng);
  Geometry far_side;                                          // a walled hole's plate's far side
  if (what == "bump on a pipe" || what == "hole in a pipe") { // a pipe of twice the patch's radius
    s.type = what == "bump on a pipe" ? "bump" : "hole";
    if (s.type == "bump")
      s.truth = std::make_unique<BumpTemplate>(BumpParams{pose, 0.4 * f, f, f / aspect}, patch);
    else
      s.truth = std::make_unique<HoleTemplate>(HoleParams{pose, f, f / aspect, 0, 0}, patch);
    s.truth->base = Base{BaseType::cylinder, -1 / (16 * f), 0, M_PI * u(rng)};
  } else if (what == "bump" || what == "cavity") {
    s.type = "bump";
    s.truth = std::make_unique<BumpTemplate>(BumpParams{pose, (what == "bump" ? 0.4 : -0.4) * f, f, f / aspect}, patch);
  } else if (what == "ridge" || what == "groove") {
    s.type = "ridge";
    s.truth = std::make_unique<RidgeTemplate>(RidgeParams{pose, (what == "ridge" ? 0.3 : -0.3) * f, f}, patch);
  } else if (what == "step up" || what == "step down") {
    s.type = "step";
    s.truth = std::make_unique<StepTemplate>(StepParams{pose, (what == "step up" ? 0.3 : -0.3) * f, f}, patch);
  } else {
    s.type = "hole";
    const double depth = what == "walled hole" ? f : 0;
    s.truth = std::make_unique<HoleTemplate>(HoleParams{pose, f, f / aspect, depth, 0}, patch);
    if (depth > 0) {
      Pose under = pose;
      under.center = pose.center - depth * n;
      const HoleTemplate bottom(HoleParams{under, f, f / aspect, 0, 0}, square_patch(under, 8 * f));
      far_side = mesh_of(bottom);
    }
  }
  ScanOptions o;
  o.points = 20000, o.noise = s.noise, o.seed = static_cast<unsigned>(rng()), o.with_normals = false;
  s.mesh = mesh_of(*s.truth);
  if (!far_side.points.empty()) s.mesh = merged_turned(s.mesh, far_side);
  s.points = sample_surface(s.mesh, o);
  s.points.faces.clear();
  template_kind(s.truth->type()).canonicalize(*s.truth, false);
  return s;
}

struct Rule {
  std::string name;
  bool sphere;
  double size;  // in footprints
  double shift; // in footprints
};

std::vector<Rule> rules() {
  std::vector<Rule> out;
  for (double size : {1.5, 2.0, 3.0})
    for (double shift : {0.0, 1.0 / 3})
      for (bool sphere : {true, false}) {
        char name[64];
        std::snprintf(name, sizeof name, "%s %.1f%s", sphere ? "sphere" : "box", size, shift > 0 ? " shifted" : "");
        out.push_back({name, sphere, size, shift});
      }
  return out;
}

std::string roi_for(const Scene& s, const Rule& r, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 2 * M_PI);
  const Pose pose = s.truth->pose();
  const double a = u(rng);
  const Vec3 c = pose.center +
                 r.shift * s.footprint * (std::cos(a) * pose.axis() + std::sin(a) * pose.normal().cross(pose.axis()));
  const double R = r.size * s.footprint;
  char text[200];
  if (r.sphere)
    std::snprintf(text, sizeof text, "sphere:%.17g,%.17g,%.17g,%.17g", c.x(), c.y(), c.z(), R);
  else
    std::snprintf(text, sizeof text, "box:%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", c.x() - R, c.y() - R, c.z() - R,
                  c.x() + R, c.y() + R, c.z() + R);
  return text;
}

} // namespace

TEST_CASE("one feature, the same answer however its region is drawn", "[regions]") {
  std::mt19937 rng(20261225);
  const std::vector<Rule> all = rules();
  std::map<std::string, std::map<std::string, std::map<std::string, int>>> confusion; // rule -> truth -> got
  int cases = 0, run = 0, right = 0, within = 0, measured = 0;
  // point sets at noise 0.02% and 3% of the footprint, meshes (without noise) once
  for (double noise_share : {0.0002, 0.03, 0.0})
    for (const std::string& what : kScenes) {
      const Scene s = make_scene(what, rng, noise_share);
      {
        const bool mesh = noise_share == 0;
        const Geometry& input = mesh ? s.mesh : s.points;
        for (const Rule& rule : all) {
          const std::string roi = roi_for(s, rule, rng); // (drawn for every case: a subset's are the whole's)
          if (cases++ % static_cast<int>(test::suite_every())) continue;
          ++run;
          const std::string label = s.name + (mesh ? " mesh" : " points") + ", noise " +
                                    std::to_string(100 * noise_share) + "%, footprint " + std::to_string(s.footprint) +
                                    ", " + rule.name;
          INFO(label);
          RegionSampling how;
          Geometry surface;
          const Geometry samples = region_of(input, Roi::parse(roi), s.name, 20000, &how, mesh ? &surface : nullptr);
          const Region region = prepare_region(samples, s.name, test::engine(), mesh ? &surface : nullptr);
          const Recognition rec = recognize(region);
          const std::string got = to_string(rec.type);
          confusion[rule.name][s.type][got]++;
          right += got == s.type;
          if (got != s.type) {
            std::printf("%-60s -> %s\n", label.c_str(), got.c_str());
            // (FFIT_REGIONS_DUMP=DIR: the scan written there, for `ffit recognize FILE --roi ...`)
            if (const char* dir = std::getenv("FFIT_REGIONS_DUMP")) {
              const std::string file = std::string(dir) + "/regions-" + std::to_string(run) + (mesh ? ".off" : ".xyz");
              mesh ? write_off(file, input) : write_xyz(file, input);
              std::printf("  %s --roi %s\n", file.c_str(), roi.c_str());
            }
            continue;
          }
          const FitResult* fit = nullptr;
          for (const FitResult& c : rec.candidates)
            if (to_string(c.type) == s.type) fit = &c;
          REQUIRE(fit);
          const Eigen::VectorXd q = fit->fitted->parameters(), t = s.truth->parameters();
          const std::vector<std::string> names = fit->fitted->parameter_names();
          // (the type's own intrinsics: a curved base's entries measure the base, and its angle is
          // the turn of its principal direction from an axis a round feature leaves free)
          const auto intrinsics = static_cast<Eigen::Index>(template_kind(fit->type).intrinsics().size());
          for (Eigen::Index i = 0; i < intrinsics; ++i) {
            const Eigen::Index k = 6 + i;
            // (a bare point set's feature is reported the side up its canonical form says; a hole
            // without a wall has no depth to measure, and none has a chamfer here)
            const double got_k = std::abs(q[k]), want = std::abs(t[k]);
            const std::string& name = names[static_cast<std::size_t>(k)];
            if (s.type == "hole" && (name == "chamfer" || (name == "depth" && want == 0))) continue;
            const double se = fit->standard_errors.intrinsic[i];
            // (a through hole's depth ends where its wall meets the far side, within a few
            // noise levels of it)
            const double tolerance = std::max(3 * se, 0.01 * s.footprint) + (name == "depth" ? 3 * s.noise : 0.0);
            ++measured;
            const bool ok = std::abs(got_k - want) <= tolerance;
            within += ok;
            if (!ok) std::printf("%-60s %s %.5g, truth %.5g (SE %.3g)\n", label.c_str(), name.c_str(), q[k], t[k], se);
          }
        }
      }
    }
  for (const auto& [rule, matrix] : confusion) test::print_confusion(("Regions drawn as a " + rule).c_str(), matrix);
  std::printf(
      "\nthe right type in %d of %d regions; parameters within 3 standard errors (or 1%% of the footprint) in %d "
      "of %d\n",
      right, run, within, measured);
  // Not yet every region: a hole through a plate whose far side the region holds is `none` on a
  // point set (its far side's points are more than a quarter of the region: docs/limitations.md),
  // and a few regions shifted off a groove or a hole on a mesh go wrong. These floors are what the
  // method reaches today (334 of 360 regions, 785 of 790 parameters): a change that loses regions
  // fails here, and they rise as the cases above are mended.
  // (a subset, FFIT_SUITE_EVERY, is for the sanitizers' code paths, not these statistics)
  if (test::suite_every() == 1) {
    CHECK(run == 360);
    CHECK(right >= 334);
    CHECK(within * 790 >= 785 * measured);
  } else {
    CHECK(2 * right >= run);
  }
}
