// Curved bases (docs/templates.md, "Bases"): the surfaces, their exact derivatives, and the
// forms a template keeps through its canonical form and a similarity.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <vector>

#include "ffit/kernel/error.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/step.h"
#include "ffit/templates/templates.h"

using namespace ffit;

namespace {

Pose tilted() { return Pose::from_axes(Vec3(0.2, 0.1, -0.3), Vec3(0.2, -0.1, 1).normalized(), Vec3(1, 0.5, 0)); }

Patch patch_at(const Pose& pose, double L) {
  Patch p;
  p.center = pose.center + 0.3 * pose.axis();
  p.length_x = L, p.length_y = 0.9 * L;
  return p;
}

// One template of each type fitted in a region, on the base given.
std::vector<std::unique_ptr<FeatureTemplate>> on_base(const Base& base) {
  const Pose pose = tilted();
  const Patch patch = patch_at(pose, 12);
  std::vector<std::unique_ptr<FeatureTemplate>> all;
  all.push_back(std::make_unique<BumpTemplate>(BumpParams{pose, 1.2, 2.5, 1.5}, patch));
  all.push_back(std::make_unique<RidgeTemplate>(RidgeParams{pose, -0.8, 1.7}, patch));
  all.push_back(std::make_unique<HoleTemplate>(HoleParams{pose, 2.5, 1.6, 0.7, 0.2}, patch));
  all.push_back(std::make_unique<StepTemplate>(StepParams{pose, 0.9, 1.3}, patch));
  for (auto& t : all) t->base = base;
  return all;
}

std::vector<Base> curved_bases() {
  return {
      {BaseType::cylinder, -0.07, 0, 0.4}, {BaseType::sphere, 0.06, 0.06, 0}, {BaseType::quadric, -0.05, 0.03, -0.7}};
}

} // namespace

TEST_CASE("a curved base adds its three entries to the parameter vector, by name", "[bases]") {
  for (const Base& base : curved_bases())
    for (const auto& t : on_base(base)) {
      const std::vector<std::string> names = t->parameter_names();
      const Eigen::VectorXd q = t->parameters();
      REQUIRE(static_cast<Eigen::Index>(names.size()) == q.size());
      REQUIRE(q.size() == 6 + static_cast<Eigen::Index>(t->kind().intrinsics().size()) + 3);
      CHECK(names[names.size() - 3] == "base_k1");
      CHECK(names.back() == "base_angle");
      CHECK(q[q.size() - 3] == base.k1);
      // a vector of the plane's size is refused, naming the base
      CHECK_THROWS_AS(t->set_parameters(q.head(q.size() - 3)), InvalidArgument);
    }
  CHECK(base_type_from_string("cylinder") == BaseType::cylinder);
  CHECK_THROWS_AS(base_type_from_string("torus"), InvalidArgument);
}

TEST_CASE("a cylinder and a sphere base are exact: the flat surround lies at their radius", "[bases]") {
  const Pose pose = tilted();
  const Patch patch = patch_at(pose, 12);
  for (double k : {-0.08, 0.05}) {
    const double R = 1 / std::abs(k);
    // where the base curves towards the normal (k > 0) its center lies on the normal's side
    const Vec3 center = pose.center + (k > 0 ? R : -R) * pose.normal();
    // a bump of height 0 is its base alone
    BumpTemplate sphere(BumpParams{pose, 0.0, 1, 1}, patch);
    sphere.base = {BaseType::sphere, k, k, 0};
    double worst = 0;
    for (const Sample& s : sphere.layout(12).inner.samples)
      worst = std::max(worst, std::abs((sphere.point(s) - center).norm() - R));
    CHECK(worst < 1e-12 * R);
    // the cylinder's axis along y' = the direction at angle + 90 degrees
    const double a = 0.6;
    BumpTemplate cylinder(BumpParams{pose, 0.0, 1, 1}, patch);
    cylinder.base = {BaseType::cylinder, k, 0, a};
    const Vec3 along = -std::sin(a) * pose.axis() + std::cos(a) * pose.v();
    worst = 0;
    for (const Sample& s : cylinder.layout(12).inner.samples) {
      const Vec3 d = cylinder.point(s) - center;
      worst = std::max(worst, std::abs((d - d.dot(along) * along).norm() - R));
    }
    CHECK(worst < 1e-12 * R);
    // the distances of points off it are the exact ones (to the noise's square over R)
    std::vector<Vec3> points;
    std::vector<double> truth;
    for (int i = 0; i < 40; ++i) {
      const double x = -4 + 0.2 * i, y = 3 - 0.15 * i, off = 0.05 * std::sin(1.7 * i);
      const Vec3 on = sphere.point(Sample{0, x, y, 0});
      const Vec3 out = (on - center).normalized();
      points.push_back(on + off * out);
      truth.push_back(k > 0 ? -off : off); // positive on the normal's side
    }
    Eigen::VectorXd d;
    sphere.surface_distances(points, d, nullptr);
    for (std::size_t i = 0; i < truth.size(); ++i) CHECK(std::abs(d[static_cast<Eigen::Index>(i)] - truth[i]) < 1e-6);
  }
}

TEST_CASE("curved bases: points' and distances' Jacobians match central differences", "[bases][gradient]") {
  for (const Base& base : curved_bases()) {
    for (const auto& t : on_base(base)) {
      INFO(t->name() << " on a " << to_string(base.type));
      const Eigen::VectorXd q0 = t->parameters();
      // the surface's points
      const Layout layout = t->layout(9);
      std::vector<Sample> samples = layout.inner.samples;
      samples.insert(samples.end(), layout.outer.samples.begin(), layout.outer.samples.end());
      std::vector<Vec3> batch;
      Eigen::MatrixXd JB;
      t->points(samples, batch, JB);
      double worst = 0, worst_batch = 0;
      auto copy = t->clone();
      for (std::size_t i = 0; i < samples.size(); i += 2) {
        Eigen::Matrix3Xd J;
        const Vec3 p = t->point(samples[i], J);
        worst_batch = std::max(worst_batch,
                               (p - batch[i]).norm() + (J - JB.middleRows<3>(3 * static_cast<Eigen::Index>(i))).norm());
        for (Eigen::Index k = 0; k < q0.size(); ++k) {
          const double h = 1e-6 * std::max(1.0, std::abs(q0[k]));
          Eigen::VectorXd qp = q0, qm = q0;
          qp[k] += h, qm[k] -= h;
          copy->set_parameters(qp);
          const Vec3 fp = copy->point(samples[i]);
          copy->set_parameters(qm);
          const Vec3 fm = copy->point(samples[i]);
          worst = std::max(worst, ((fp - fm) / (2 * h) - J.col(k)).norm() / std::max(1.0, J.col(k).norm()));
        }
      }
      CHECK(worst < 1e-5);
      CHECK(worst_batch == 0.0);
      // the distances of points on and off the surface
      const Pose pose = t->pose();
      std::vector<Vec3> points;
      for (const Vec3& l : {Vec3(0.3, 0.2, 1.4), Vec3(1.1, -0.6, 0.5), Vec3(-1.8, 0.9, -0.3), Vec3(4.0, 3.0, 0.2),
                            Vec3(0.5, 1.2, -0.4), Vec3(2.0, -1.0, -1.1), Vec3(-3.5, -2.5, 0.6)})
        points.push_back(pose.to_world(l));
      Eigen::VectorXd d;
      Eigen::MatrixXd J;
      t->surface_distances(points, d, &J);
      REQUIRE(J.cols() == q0.size());
      for (Eigen::Index k = 0; k < q0.size(); ++k) {
        auto plus = t->clone(), minus = t->clone();
        Eigen::VectorXd qp = q0, qm = q0;
        qp[k] += 1e-6, qm[k] -= 1e-6;
        plus->set_parameters(qp), minus->set_parameters(qm);
        Eigen::VectorXd dp, dm;
        plus->surface_distances(points, dp, nullptr);
        minus->surface_distances(points, dm, nullptr);
        const Eigen::VectorXd fd = (dp - dm) / 2e-6;
        // a sphere's held entries move nothing
        if (base.type == BaseType::sphere && k >= q0.size() - 2) continue;
        INFO("parameter " << k << ": analytic " << J.col(k).transpose() << " differences " << fd.transpose());
        CHECK((fd - J.col(k)).cwiseAbs().maxCoeff() <= 1e-5 * std::max(1.0, J.col(k).cwiseAbs().maxCoeff()));
      }
    }
  }
}

TEST_CASE("a template on a curved base keeps its surface through its canonical form and a similarity", "[bases]") {
  for (const Base& base : curved_bases()) {
    for (const auto& t : on_base(base)) {
      INFO(t->name() << " on a " << to_string(base.type));
      // its canonical form on bare points: a groove's normal flipped, a bump's axes swapped
      auto c = t->clone();
      if (auto* b = dynamic_cast<BumpTemplate*>(c.get()))
        b->params.height = -1.2, std::swap(b->params.radius_u, b->params.radius_v);
      auto original = c->clone();
      const Pose before = c->pose();
      c->kind().canonicalize(*c, false);
      carry_base(*c, before);
      std::vector<Vec3> points;
      for (int i = 0; i < 30; ++i)
        points.push_back(before.to_world(Vec3(-4 + 0.27 * i, 2.5 - 0.19 * i, 0.3 * std::cos(i))));
      Eigen::VectorXd d0, d1;
      original->surface_distances(points, d0, nullptr);
      c->surface_distances(points, d1, nullptr);
      CHECK((d0.cwiseAbs() - d1.cwiseAbs()).cwiseAbs().maxCoeff() < 1e-9);
      // a similarity: distances scale with it
      const Mat3 R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
      const Vec3 o(5, -2, 1);
      const double s = 3.5;
      const std::unique_ptr<FeatureTemplate> moved = transformed(*t, R, o, s);
      std::vector<Vec3> moved_points;
      for (const Vec3& p : points) moved_points.push_back(o + s * R * p);
      t->surface_distances(points, d0, nullptr);
      moved->surface_distances(moved_points, d1, nullptr);
      CHECK((s * d0 - d1).cwiseAbs().maxCoeff() < 1e-9 * s);
    }
  }
}

// ---- fits and decisions on curved bases ----------------------------------------------------------

#include "ffit/fitting/fit.h"
#include "ffit/templates/shapes.h"
#include "support.h"

namespace {

struct CurvedCase {
  std::string name; // what it is
  std::string type; // the type it is ("none": the base alone)
  Base base;        // the truth's base (its curvature in 1 / patch units of 16)
  double height;    // bump, ridge, step: h; hole: radius_u
};

std::string text(const Eigen::VectorXd& q) {
  std::string out;
  for (Eigen::Index i = 0; i < q.size(); ++i) out += std::to_string(q[i]) + " ";
  return out;
}

std::unique_ptr<FeatureTemplate> curved_truth(const CurvedCase& c, double spin) {
  const Vec3 n = Vec3(0.25, -0.15, 1).normalized();
  const Vec3 u0 = any_perpendicular(n);
  const Pose pose = Pose::from_axes(Vec3(3, -2, 5), n, std::cos(spin) * u0 + std::sin(spin) * n.cross(u0));
  Patch patch;
  patch.center = pose.center, patch.reference = pose.axis(), patch.length_x = patch.length_y = 16;
  std::unique_ptr<FeatureTemplate> t;
  if (c.type == "bump")
    t = std::make_unique<BumpTemplate>(BumpParams{pose, c.height, 3.2, 2.2}, patch);
  else if (c.type == "ridge")
    t = std::make_unique<RidgeTemplate>(RidgeParams{pose, c.height, 1.6}, patch);
  else if (c.type == "step")
    t = std::make_unique<StepTemplate>(StepParams{pose, c.height, 1.6}, patch);
  else if (c.type == "hole")
    t = std::make_unique<HoleTemplate>(HoleParams{pose, c.height, 0.8 * c.height, 0.0}, patch);
  else
    t = std::make_unique<BumpTemplate>(BumpParams{pose, 0.0, 3, 3}, patch);
  t->base = c.base;
  return t;
}

} // namespace

// Bumps, ridges (along a pipe and around it), steps and holes on cylinders and spheres, outside
// and inside, of radii twice and four times the patch (and the panel, 25 under a patch
// of 16), and each base alone; clean (noise 0.02% of the patch) and degraded (1%, with 5% stray
// points and a corner of the patch missing). The type, the base's type and radius, and the
// feature's parameters against the truth: within 2% clean, 5% degraded.
TEST_CASE("features on cylinders and spheres: the type, the base and the sizes", "[suite][bases]") {
  const double R2 = 32, R4 = 64; // twice and four times the patch
  const std::vector<CurvedCase> cases = {
      {"bump on a cylinder R 25 (the panel)", "bump", {BaseType::cylinder, -1 / 25.0, 0, 0.4}, 1.5},
      {"bump inside a cylinder R 64", "bump", {BaseType::cylinder, 1 / R4, 0, -0.3}, 1.5},
      {"bump on a sphere R 32", "bump", {BaseType::sphere, -1 / R2, -1 / R2, 0}, 1.5},
      {"bump inside a sphere R 64", "bump", {BaseType::sphere, 1 / R4, 1 / R4, 0}, 1.5},
      {"rib along a pipe R 32", "ridge", {BaseType::cylinder, -1 / R2, 0, M_PI / 2}, 1.0},
      {"ring around a pipe R 32", "ridge", {BaseType::cylinder, -1 / R2, 0, 0}, 1.0},
      {"ridge on a sphere R 64", "ridge", {BaseType::sphere, -1 / R4, -1 / R4, 0}, 1.0},
      {"groove inside a pipe R 64", "ridge", {BaseType::cylinder, 1 / R4, 0, 1.0}, -1.0},
      {"step on a pipe R 32", "step", {BaseType::cylinder, -1 / R2, 0, 0.3}, 1.0},
      {"step on a sphere R 64", "step", {BaseType::sphere, 1 / R4, 1 / R4, 0}, 1.0},
      {"hole through a pipe wall R 32", "hole", {BaseType::cylinder, -1 / R2, 0, 0.7}, 2.5},
      {"hole through a pipe wall R 64, inside", "hole", {BaseType::cylinder, 1 / R4, 0, -0.2}, 3.0},
      {"hole through a sphere R 32", "hole", {BaseType::sphere, 1 / R2, 1 / R2, 0}, 2.5},
      {"a pipe R 25 alone", "none", {BaseType::cylinder, -1 / 25.0, 0, 0.4}, 0},
      {"a sphere R 32 alone", "none", {BaseType::sphere, 1 / R2, 1 / R2, 0}, 0},
  };
  std::map<std::string, std::map<std::string, int>> confusion;
  std::size_t count = 0;
  for (const CurvedCase& c : cases)
    for (bool degraded : {false, true}) {
      if (count++ % test::suite_every()) continue;
      const std::unique_ptr<FeatureTemplate> truth = curved_truth(c, degraded ? 2.1 : 0.5);
      ScanOptions o;
      o.points = 8000, o.noise = (degraded ? 0.01 : 0.0002) * 16, o.seed = 40 + static_cast<unsigned>(count);
      o.with_normals = false, o.outlier_fraction = degraded ? 0.05 : 0.0;
      const Pose pose = truth->pose();
      if (degraded) // a corner of the patch
        o.missing = [pose](const Vec3& p) { return (pose.to_local(p).head<2>() - Eigen::Vector2d(8, -8)).norm() < 4; };
      const Region region = prepare_region(sample_template(*truth, o, 90));
      const Recognition rec = recognize(region);
      confusion[c.type][to_string(rec.type)]++;
      const double tolerance = degraded ? 0.05 : 0.02;
      INFO(c.name << (degraded ? ", degraded" : ", clean") << ": recognized " << to_string(rec.type));
      CHECK(to_string(rec.type) == c.type);
      if (to_string(rec.type) != c.type)
        for (const FitResult& f : rec.candidates)
          std::printf("    %s on a %s: found %d, bic %.1f against %.1f; %s\n", to_string(f.type).c_str(),
                      to_string(f.fitted->base.type).c_str(), f.found, f.score.bic, rec.none.bic, f.failure.c_str()),
              std::printf("      %s\n      start %s\n", text(f.fitted->parameters()).c_str(),
                          text(f.start->parameters()).c_str());
      const double R = 1 / std::abs(c.base.k1);
      if (!rec.type) {
        INFO("the base alone: a " << to_string(rec.none_base.type) << " of radius " << 1 / std::abs(rec.none_base.k1));
        CHECK(rec.none_base.type == c.base.type);
        CHECK(std::abs(1 / std::abs(rec.none_base.k1) / R - 1) < tolerance);
        std::printf("%-40s %-8s none, on a %-8s R %.3f (truth %.1f)\n", c.name.c_str(), degraded ? "degraded" : "clean",
                    to_string(rec.none_base.type).c_str(), 1 / std::abs(rec.none_base.k1), R);
        continue;
      }
      const FitResult* fit = nullptr;
      for (const FitResult& f : rec.candidates)
        if (f.type == *rec.type) fit = &f;
      REQUIRE(fit);
      const Base& base = fit->fitted->base;
      const double fitted_R = 1 / std::abs(base.k1);
      const Eigen::VectorXd q = fit->fitted->parameters(), t = truth->parameters();
      std::printf("%-40s %-8s %-5s on a %-8s R %.3f (truth %.1f):", c.name.c_str(), degraded ? "degraded" : "clean",
                  to_string(rec.type).c_str(), to_string(base.type).c_str(), fitted_R, R);
      double worst = 0;
      const std::vector<ParameterSpec>& specs = fit->fitted->kind().intrinsics();
      for (std::size_t k = 0; k < specs.size(); ++k) {
        const double truth_k = t[6 + static_cast<Eigen::Index>(k)], got = q[6 + static_cast<Eigen::Index>(k)];
        if (truth_k == 0) continue; // a sheet's depth
        // (on bare points the sign of a height is the canonical form's: a groove is a ridge under a flipped normal)
        const double e = std::abs(std::abs(got) / std::abs(truth_k) - 1);
        std::printf(" %s %.4f (%.4f)", specs[k].name.c_str(), got, truth_k);
        INFO(specs[k].name << " " << got << " against " << truth_k);
        CHECK(e < tolerance);
        worst = std::max(worst, e);
      }
      std::printf("  worst %.2f%%\n", 100 * worst);
      INFO("on a " << to_string(base.type) << " of radius " << fitted_R);
      CHECK(base.type == c.base.type);
      CHECK(std::abs(fitted_R / R - 1) < tolerance);
    }
  test::print_confusion("Confusion matrix on curved bases", confusion);
}

// One fit on a given base, in the unit tests (the sanitizers' subset of the suite above may hold
// no hole): a hole through a pipe wall, low noise, its rim refined on the base.
TEST_CASE("a hole through a pipe wall, fitted on a cylinder: the rim moves on the base", "[bases]") {
  const CurvedCase c{"hole through a pipe wall R 32", "hole", {BaseType::cylinder, -1 / 32.0, 0, 0.7}, 2.5};
  const std::unique_ptr<FeatureTemplate> truth = curved_truth(c, 0.5);
  ScanOptions o;
  o.points = 8000, o.noise = 0.0002 * 16, o.seed = 61, o.with_normals = false;
  const Region region = prepare_region(sample_template(*truth, o, 90));
  FitOptions options;
  options.base = BaseType::cylinder;
  const FitResult fit = fit_template(region, TemplateType::hole, options);
  INFO(fit.failure);
  CHECK(fit.found);
  REQUIRE(fit.fitted->base.type == BaseType::cylinder);
  const HoleParams& h = dynamic_cast<const HoleTemplate&>(*fit.fitted).params;
  CHECK(std::abs(h.radius_u / 2.5 - 1) < 0.02);
  CHECK(std::abs(h.radius_v / 2.0 - 1) < 0.02);
  CHECK(std::abs(1 / std::abs(fit.fitted->base.k1) / 32 - 1) < 0.02);
  // the residuals are the noise's: the base was not turned with the rim
  CHECK(fit.score.noise < 1.2 * o.noise);
  CHECK(fit.score.bic < fit.base_score.bic);
}

// A feature the region cuts, on a curved base: the panel's bump with the region ending across
// it. Its sizes are right, or the report says its footprint leaves the region.
TEST_CASE("a bump on a panel cut by the region: right, or warned", "[suite][bases]") {
  const std::unique_ptr<FeatureTemplate> truth =
      curved_truth({"bump", "bump", {BaseType::cylinder, -1 / 25.0, 0, 0.4}, 1.5}, 0.5);
  const Pose pose = truth->pose();
  std::size_t count = 0;
  for (double cut : {2.0, 0.0, -1.0}) { // the region ends this far along u from the bump's center (its radius is 3.2)
    if (count++ % test::suite_every()) continue;
    ScanOptions o;
    o.points = 8000, o.noise = 0.02, o.seed = 9, o.with_normals = false;
    o.missing = [pose, cut](const Vec3& p) { return pose.to_local(p).x() > cut; };
    const Region region = prepare_region(sample_template(*truth, o, 90));
    const Recognition rec = recognize(region);
    INFO("cut at x = " << cut << ": " << to_string(rec.type));
    REQUIRE(to_string(rec.type) == "bump");
    for (const FitResult& f : rec.candidates)
      if (f.type == TemplateType::bump) {
        const BumpParams& b = dynamic_cast<const BumpTemplate&>(*f.fitted).params;
        bool leaves = false;
        for (const FitWarning& w : f.warnings) leaves = leaves || w.code == "leaves_region";
        const bool right = std::abs(b.height / 1.5 - 1) < 0.05 && std::abs(b.radius_u / 3.2 - 1) < 0.05 &&
                           std::abs(b.radius_v / 2.2 - 1) < 0.05;
        INFO("height " << b.height << ", radii " << b.radius_u << " x " << b.radius_v << ", leaves_region " << leaves
                       << ", on a " << to_string(f.fitted->base.type));
        CHECK((right || leaves));
        if (cut <= 0) CHECK(leaves); // half of its footprint or more lies outside
        std::printf("cut at %4.1f: height %.4f radii %.4f x %.4f on a %s, leaves_region %d\n", cut, b.height,
                    b.radius_u, b.radius_v, to_string(f.fitted->base.type).c_str(), leaves);
      }
  }
}

// A curved base asked for that the region's base alone cannot be fitted as (too few points): the
// fit is on a plane, and says so.
TEST_CASE("a base asked for that cannot be fitted is said, the fit on a plane", "[bases]") {
  Geometry g;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) g.points.emplace_back(i, j, 0.01 * ((i * 7 + j * 3) % 5));
  FitOptions options;
  options.base = BaseType::sphere;
  const FitResult fit = fit_template(prepare_region(g), TemplateType::bump, options);
  CHECK(fit.fitted->base.type == BaseType::plane);
  bool said = false;
  for (const FitWarning& w : fit.warnings) said = said || w.code == "base_not_fitted";
  CHECK(said);
}
