// Shape control: edits through the fitted template's parameters, checked by refitting.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "ffit/extend/deform.h"
#include "ffit/extend/path.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/mesh_check.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "support.h"

using namespace ffit;
using ffit::test::eigen_points;
using ffit::test::largest_move;

namespace {

// The distance from p to the polyline of a track's path, and the arc length of its foot.
struct Foot {
  double distance = 0, arc = 0;
};
Foot foot_on(const TrackPath& path, const Vec3& p) {
  Foot best{std::numeric_limits<double>::infinity(), 0};
  const std::size_t segments = path.closed ? path.size() : path.size() - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const Vec3 a = path.centers[i], b = path.centers[(i + 1) % path.size()];
    const double len = (b - a).norm();
    const double t = std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0);
    const double d = (a + t * (b - a) - p).norm();
    if (d < best.distance) best = {d, path.arc[i] + t * len};
  }
  return best;
}

PointSetDistance tree_of(const std::vector<Vec3>& pts) {
  std::vector<Point> p;
  for (const Vec3& v : pts) p.push_back(to_point(v));
  return PointSetDistance(p);
}

std::vector<Vec3> tube_scan(const std::vector<Vec3>& c, bool closed, std::size_t n, unsigned seed) {
  ScanOptions o;
  o.points = n, o.noise = 0.01, o.seed = seed, o.with_normals = false;
  return eigen_points(sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), closed, 48), o));
}

// The steps of a track whose centers lie at least `margin` from both ends of the path (by arc).
std::vector<TrackStep> interior(const Track& t, double margin) {
  std::vector<TrackStep> out;
  double arc = 0;
  std::vector<double> arcs{0};
  for (std::size_t i = 1; i < t.steps.size(); ++i)
    arcs.push_back(arc += (t.steps[i].center - t.steps[i - 1].center).norm());
  for (std::size_t i = 0; i < t.steps.size(); ++i)
    if (arcs[i] >= margin && arcs[i] <= arc - margin) out.push_back(t.steps[i]);
  return out;
}

} // namespace

TEST_CASE("deforming a tube: identity, radius x1.8, straightened", "[deform][tube]") {
  const std::vector<Vec3> c = helix_centerline(5, 6, 2, 800);
  const std::vector<Vec3> scan = tube_scan(c, false, 30000, 41);
  const PointSetDistance data = tree_of(scan);
  const Vec3 start = scan[0];
  const Track t = track_tube(data, start);
  REQUIRE(t.steps.size() > 60);
  const TrackPath path = track_path(t, 8);
  const double size = path.length();

  SECTION("no change moves nothing") {
    CHECK(largest_move(scan, deform(scan, t, {})) <= 1e-9 * size);
    CHECK(largest_move(scan, deform(scan, t, {Edit::scale("radius", 1.0)})) <= 1e-9 * size);
  }
  SECTION("radius x1.8") {
    const std::vector<Vec3> edited = deform(scan, t, {Edit::scale("radius", 1.8)});
    // away from the path's ends (the edit fades in over two radii there), every wall point's
    // distance to the fitted path is 1.8 times what it was
    double worst = 0;
    std::size_t checked = 0;
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const Foot before = foot_on(path, scan[i]), after = foot_on(path, edited[i]);
      if (before.arc < 3 || before.arc > path.length() - 3) continue;
      worst = std::max(worst, std::abs(after.distance / before.distance / 1.8 - 1));
      ++checked;
    }
    const Track refit = track_tube(tree_of(edited), edited[0]);
    REQUIRE(refit.steps.size() > 40);
    double worst_radius = 0;
    for (const TrackStep& s : interior(refit, 4))
      worst_radius = std::max(worst_radius, std::abs(s.value("radius") / (1.8 * 1.0) - 1));
    std::printf(
        "deform tube radius x1.8: %zu wall points, distance ratio within %.3f%% of 1.8; refit %zu steps, radius within "
        "%.2f%% of 1.8 r\n",
        checked, 100 * worst, refit.steps.size(), 100 * worst_radius);
    CHECK(checked > 20000);
    CHECK(worst <= 0.01);
    CHECK(worst_radius <= 0.02);
  }
  SECTION("straightened") {
    const std::vector<Vec3> edited = deform(scan, t, {Edit::straighten()});
    const Track refit = track_tube(tree_of(edited), edited[0]);
    // the interior of the refitted path against a straight line through its ends
    const std::vector<TrackStep> in = interior(refit, 4);
    REQUIRE(in.size() > 40);
    const Vec3 a = in.front().center, d = (in.back().center - a).normalized();
    double deviation = 0, worst_radius = 0;
    for (const TrackStep& s : in) {
      deviation = std::max(deviation, ((s.center - a) - (s.center - a).dot(d) * d).norm());
      worst_radius = std::max(worst_radius, std::abs(s.value("radius") - 1));
    }
    std::printf(
        "deform tube straightened: refit %zu steps, length %.3f against the fitted path's %.3f (%.2f%%), largest "
        "deviation from a line %.4f r, "
        "radius within %.2f%%\n",
        refit.steps.size(), refit.length, t.length, 100 * (refit.length / t.length - 1), deviation, 100 * worst_radius);
    CHECK(deviation <= 0.02);
    CHECK(std::abs(refit.length / t.length - 1) <= 0.01);
    CHECK(worst_radius <= 0.02);
  }
}

TEST_CASE("deforming a tube: a wave along a straight tube", "[deform][tube]") {
  // a straight tube along x, 40 radii long
  std::vector<Vec3> c;
  for (int i = 0; i <= 400; ++i) c.emplace_back(0.1 * i, 0, 0);
  const std::vector<Vec3> scan = tube_scan(c, false, 25000, 43);
  const Track t = track_tube(tree_of(scan), scan[0]);
  const double A = 1.0, lambda = 16.0;
  DeformOptions o;
  o.end_band = 1.0;
  const std::vector<Vec3> edited = deform(scan, t, {Edit::wave(A, lambda)}, o);
  const Track refit = track_tube(tree_of(edited), edited[0]);
  // the sideways offset of the refitted centers, along the path's first frame normal, against
  // A sin(2 pi s / lambda) with s the arc length from the fitted path's first sample
  const TrackPath path = track_path(t, 8);
  const Vec3 n0 = path.frames.front().normal, x0 = path.centers.front(), ex = path.frames.front().tangent;
  double num = 0, den = 0, worst_radius = 0;
  for (const TrackStep& s : interior(refit, 3)) {
    const double arc = (s.center - x0).dot(ex);
    if (arc < 1.5 || arc > path.length() - 1.5) continue; // the fade at the ends
    const double want = std::sin(2 * M_PI * arc / lambda);
    num += (s.center - x0).dot(n0) * want, den += want * want;
    worst_radius = std::max(worst_radius, std::abs(s.value("radius") - 1));
  }
  const double amplitude = num / den;
  std::printf(
      "deform tube wave (A %.2f, lambda %.1f): refit %zu steps, amplitude %.4f (%.2f%%), radius within %.2f%%\n", A,
      lambda, refit.steps.size(), amplitude, 100 * (amplitude / A - 1), 100 * worst_radius);
  CHECK(std::abs(amplitude / A - 1) <= 0.03);
  CHECK(worst_radius <= 0.02);
}

namespace {

// A scan of `truth` over a patch 1.5 times its own (sampled from a template on the larger patch),
// the fitted region the points within the truth's own patch.
struct PatchCase {
  std::vector<Vec3> all;
  std::vector<std::size_t> region; // indices into all
};
PatchCase patch_scan(const FeatureTemplate& wide, const Pose& pose, double L, unsigned seed) {
  ScanOptions o;
  o.points = 40000, o.noise = 0.003 * L, o.seed = seed, o.with_normals = false;
  PatchCase pc;
  pc.all = eigen_points(sample_template(wide, o, 120));
  for (std::size_t i = 0; i < pc.all.size(); ++i) {
    const Vec3 l = pose.to_local(pc.all[i]);
    if (std::abs(l.x()) <= L / 2 && std::abs(l.y()) <= L / 2) pc.region.push_back(i);
  }
  return pc;
}

Geometry geometry_of(const std::vector<Vec3>& all, const std::vector<std::size_t>& idx) {
  Geometry g;
  for (std::size_t i : idx) g.points.push_back(to_point(all[i]));
  return g;
}

// Points of `all` whose positions in `a` and `b` differ, outside `fitted`'s patch (by `a`).
std::size_t moved_outside(const std::vector<Vec3>& a, const std::vector<Vec3>& b, const FeatureTemplate& fitted) {
  const PatchFrame f = patch_frame(*fitted.base_patch(), fitted.pose());
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const Vec3 d = a[i] - f.c;
    const bool outside = std::abs(d.dot(f.e1)) > fitted.base_patch()->length_x / 2 ||
                         std::abs(d.dot(f.e2)) > fitted.base_patch()->length_y / 2;
    n += outside && a[i] != b[i];
  }
  return n;
}

} // namespace

TEST_CASE("deforming a bump, a hole and a step through their parameters", "[deform][patch]") {
  const double L = 16;
  const Pose pose = Pose::from_axes(Vec3(1, -2, 0.5), Vec3(0.2, -0.1, 1).normalized(), Vec3(1, 0.4, 0));
  Patch wide;
  wide.center = pose.center, wide.reference = pose.axis(), wide.length_x = wide.length_y = 1.5 * L;
  SECTION("bump height x0.5") {
    BumpParams p;
    p.pose = pose, p.height = 2.0, p.radius_u = 3.5, p.radius_v = 2.2;
    const PatchCase pc = patch_scan(BumpTemplate(p, wide), pose, L, 51);
    const FitResult fit = fit_template(prepare_region(geometry_of(pc.all, pc.region)), TemplateType::bump);
    const auto& before = dynamic_cast<const BumpTemplate&>(*fit.fitted).params;
    CHECK(largest_move(pc.all, deform(pc.all, *fit.fitted, {})) <= 1e-9 * L);
    const std::vector<Vec3> edited = deform(pc.all, *fit.fitted, {Edit::scale("height", 0.5)});
    const FitResult refit = fit_template(prepare_region(geometry_of(edited, pc.region)), TemplateType::bump);
    const auto& after = dynamic_cast<const BumpTemplate&>(*refit.fitted).params;
    std::printf(
        "deform bump height x0.5: %.4f -> %.4f (%.2f%% off half), radii %.3f, %.3f -> %.3f, %.3f; %zu points outside "
        "the patch moved\n",
        before.height, after.height, 100 * (after.height / (0.5 * before.height) - 1), before.radius_u, before.radius_v,
        after.radius_u, after.radius_v, moved_outside(pc.all, edited, *fit.fitted));
    CHECK(std::abs(after.height / (0.5 * before.height) - 1) <= 0.02);
    CHECK(std::abs(after.radius_u / before.radius_u - 1) <= 0.02);
    CHECK(std::abs(after.radius_v / before.radius_v - 1) <= 0.02);
    CHECK(moved_outside(pc.all, edited, *fit.fitted) == 0);
  }
  SECTION("hole radius x1.3") {
    HoleParams p;
    p.pose = pose, p.radius_u = 2.6, p.radius_v = 2.0;
    const PatchCase pc = patch_scan(HoleTemplate(p, wide), pose, L, 52);
    const FitResult fit = fit_template(prepare_region(geometry_of(pc.all, pc.region)), TemplateType::hole);
    const auto& before = dynamic_cast<const HoleTemplate&>(*fit.fitted).params;
    CHECK(largest_move(pc.all, deform(pc.all, *fit.fitted, {})) <= 1e-9 * L);
    const std::vector<Vec3> edited = deform(pc.all, *fit.fitted, {Edit::scale("radius", 1.3)});
    const FitResult refit = fit_template(prepare_region(geometry_of(edited, pc.region)), TemplateType::hole);
    const auto& after = dynamic_cast<const HoleTemplate&>(*refit.fitted).params;
    std::printf(
        "deform hole radius x1.3: %.4f x %.4f -> %.4f x %.4f (%.2f%%, %.2f%% off 1.3x); %zu points outside the patch "
        "moved\n",
        before.radius_u, before.radius_v, after.radius_u, after.radius_v,
        100 * (after.radius_u / (1.3 * before.radius_u) - 1), 100 * (after.radius_v / (1.3 * before.radius_v) - 1),
        moved_outside(pc.all, edited, *fit.fitted));
    CHECK(std::abs(after.radius_u / (1.3 * before.radius_u) - 1) <= 0.02);
    CHECK(std::abs(after.radius_v / (1.3 * before.radius_v) - 1) <= 0.02);
    CHECK(moved_outside(pc.all, edited, *fit.fitted) == 0);
  }
  SECTION("hole depth x2: the wall stretches as one, wherever noise put its points") {
    HoleParams p;
    p.pose = pose, p.radius_u = 2.6, p.radius_v = 2.0, p.depth = 1.0;
    const HoleTemplate truth(p, wide);
    ScanOptions o;
    o.points = 40000, o.noise = 0.01, o.seed = 54, o.with_normals = false;
    const std::vector<Vec3> scan = eigen_points(sample_template(truth, o, 120));
    Patch own = wide;
    own.length_x = own.length_y = L;
    const std::vector<Vec3> edited = deform(scan, HoleTemplate(p, own), {Edit::scale("depth", 2.0)});
    double worst = 0;
    std::size_t wall = 0;
    for (std::size_t i = 0; i < scan.size(); ++i) {
      const double z = pose.to_local(scan[i]).z(), z2 = pose.to_local(edited[i]).z();
      if (z < -0.2) worst = std::max(worst, std::abs(z2 / z - 2)), ++wall;
    }
    std::printf("deform hole depth x2: %zu wall points, depth ratio within %.4f of 2\n", wall, worst);
    CHECK(wall > 500);
    CHECK(worst < 0.02);
  }
  SECTION("step height x0.5, half-width x1.5 (through its kind alone)") {
    StepParams p;
    p.pose = pose, p.height = -1.6, p.half_width = 1.5;
    const PatchCase pc = patch_scan(StepTemplate(p, wide), pose, L, 55);
    const FitResult fit = fit_template(prepare_region(geometry_of(pc.all, pc.region)), TemplateType::step);
    REQUIRE(fit.found);
    const auto& before = dynamic_cast<const StepTemplate&>(*fit.fitted).params;
    CHECK(largest_move(pc.all, deform(pc.all, *fit.fitted, {})) <= 1e-9 * L);
    const std::vector<Vec3> edited =
        deform(pc.all, *fit.fitted, {Edit::scale("height", 0.5), Edit::scale("half_width", 1.5)});
    // the step runs on past the patch, where the edit fades out: refitted inside the band that
    // the falloff leaves alone
    std::vector<std::size_t> inner;
    for (std::size_t i : pc.region) {
      const Vec3 l = pose.to_local(pc.all[i]);
      if (std::abs(l.x()) <= 0.34 * L && std::abs(l.y()) <= 0.34 * L) inner.push_back(i);
    }
    const FitResult refit = fit_template(prepare_region(geometry_of(edited, inner)), TemplateType::step);
    const auto& after = dynamic_cast<const StepTemplate&>(*refit.fitted).params;
    std::printf(
        "deform step height x0.5, half-width x1.5: %.4f, %.4f -> %.4f, %.4f (%.2f%%, %.2f%% off); %zu points outside "
        "the patch moved\n",
        before.height, before.half_width, after.height, after.half_width,
        100 * (after.height / (0.5 * before.height) - 1), 100 * (after.half_width / (1.5 * before.half_width) - 1),
        moved_outside(pc.all, edited, *fit.fitted));
    CHECK(std::abs(after.height / (0.5 * before.height) - 1) <= 0.02);
    CHECK(std::abs(after.half_width / (1.5 * before.half_width) - 1) <= 0.02);
    CHECK(moved_outside(pc.all, edited, *fit.fitted) == 0);
    CHECK_THROWS_AS(deform({}, *fit.fitted, {Edit::scale("radius", 2)}), InvalidArgument);
  }
  SECTION("edits a template does not have") {
    BumpParams p;
    p.pose = pose;
    const BumpTemplate bump(p, wide);
    CHECK_THROWS_AS(deform({}, bump, {Edit::scale("half_width", 2)}), InvalidArgument);
    CHECK_THROWS_AS(deform({}, bump, {Edit::wave(1, 2)}), InvalidArgument);
    CHECK_THROWS_AS(deform({}, bump, {Edit::scale("height", -1)}), InvalidArgument);
  }
}

TEST_CASE("deforming a mesh of a figure-eight tube keeps its faces, orientation and no new self-intersections",
          "[deform][mesh]") {
  // lobes whose tightest bend (curvature radius 3.3) leaves room for a radius of 1.8 (the size-10
  // figure eight of the tracking tests bends to 2.1: its inner wall would fold)
  const std::vector<Vec3> c = figure_eight_centerline(16, 0.5, 480);
  const Geometry mesh = to_geometry(sweep_circle(c, std::vector<double>(c.size(), 1.0), true, 32));
  const std::vector<Vec3> vertices = eigen_points(mesh);
  const Track t = track_tube(tree_of(vertices), vertices[120 * 32]);
  REQUIRE(t.closed);
  std::vector<Vec3> normals;
  for (const Vector& n : mesh.normals) normals.push_back(to_eigen(n));
  // (straightening a closed tube opens it at its seam: the faces across the seam then span the
  // whole line, so a mesh that keeps its faces cannot be straightened without them crossing)
  for (const std::vector<Edit>& edits :
       {std::vector<Edit>{Edit::scale("radius", 1.8)}, std::vector<Edit>{Edit::wave(1.0, 12.0)}}) {
    Geometry edited = mesh;
    const std::vector<Vec3> moved = deform(vertices, t, edits, {}, normals);
    for (std::size_t i = 0; i < moved.size(); ++i) edited.points[i] = to_point(moved[i]);
    const SurfaceCheck check = check_surface(to_mesh(edited));
    // the faces of the crossing, within 3 edited radii of it, may meet (the data's walls do)
    std::size_t far = 0;
    for (const auto& pair : check.intersecting_faces)
      for (std::size_t f : pair) {
        Vec3 centroid = Vec3::Zero(), original = Vec3::Zero();
        for (int k = 0; k < 3; ++k) centroid += moved[mesh.faces[f][k]] / 3, original += vertices[mesh.faces[f][k]] / 3;
        far += original.norm() > 3 * 1.8;
      }
    std::printf(
        "deform figure-eight mesh (%s): %zu faces kept, valid %d, outward %d, %zu degenerate, %zu intersecting pairs, "
        "%zu faces of them away from the crossing\n",
        edits[0].kind == Edit::Kind::scale ? "radius x1.8" : "wave", edited.faces.size(), check.valid,
        check.outward_oriented, check.degenerate_faces, check.self_intersections, far);
    CHECK(edited.faces == mesh.faces);
    CHECK(check.valid);
    CHECK(check.outward_oriented);
    CHECK(check.degenerate_faces == 0);
    CHECK(far == 0);
  }
}

TEST_CASE("deforming a ridge that runs on past its patch: no step at the border", "[deform][patch]") {
  // a ridge along x over a 30 x 16 scan, fitted on the middle 16 x 16
  const double L = 16;
  const Pose pose = Pose::from_axes(Vec3::Zero(), Vec3::UnitZ(), Vec3::UnitX());
  RidgeParams p;
  p.pose = pose, p.height = 1.2, p.half_width = 2.0;
  Patch wide;
  wide.center = Vec3::Zero(), wide.reference = Vec3::UnitX(), wide.length_x = 30, wide.length_y = L;
  const PatchCase pc = patch_scan(RidgeTemplate(p, wide), pose, L, 53);
  const FitResult fit = fit_template(prepare_region(geometry_of(pc.all, pc.region)), TemplateType::ridge);
  const auto& before = dynamic_cast<const RidgeTemplate&>(*fit.fitted).params;
  const std::vector<Vec3> edited = deform(pc.all, *fit.fitted, {Edit::scale("height", 2.0)});
  // along the crest the displacement rises from 0 outside the patch to h inside, no faster than
  // the falloff's steepest slope (15/8 over its band) allows
  std::vector<std::pair<double, double>> crest; // (x, displacement)
  for (std::size_t i = 0; i < pc.all.size(); ++i)
    if (std::abs(pc.all[i].y()) < 0.05 * p.half_width)
      crest.emplace_back(pc.all[i].x(), (edited[i] - pc.all[i]).norm());
  std::sort(crest.begin(), crest.end());
  const double band = DeformOptions{}.falloff * fit.fitted->base_patch()->length_x,
               allowed = 1.875 * std::abs(before.height) / band;
  double steepest = 0, inside = 0, outside = 0;
  for (std::size_t i = 1; i < crest.size(); ++i)
    if (crest[i].first - crest[i - 1].first > 0.02)
      steepest =
          std::max(steepest, std::abs(crest[i].second - crest[i - 1].second) / (crest[i].first - crest[i - 1].first));
  for (const auto& [x, d] : crest) {
    if (std::abs(x) < 0.2 * L) inside = std::max(inside, d);
    if (std::abs(x) > 0.5 * fit.fitted->base_patch()->length_x + 0.5) outside = std::max(outside, d);
  }
  std::printf(
      "deform ridge height x2 across its patch border: %zu crest points, steepest displacement slope %.3f (the falloff "
      "allows %.3f), "
      "%.3f at the middle (h %.3f), %.3g beyond the patch\n",
      crest.size(), steepest, allowed, inside, before.height, outside);
  CHECK(crest.size() > 100);
  CHECK(steepest <= 1.3 * allowed); // (noise along the normal moves the samples' own offsets a little)
  CHECK(std::abs(inside / std::abs(before.height) - 1) <= 0.02);
  CHECK(outside == 0);
}

namespace {

// A ridge (h 0.5, w 1) along the arc of radius 24 about (0, -14), over [-10, 10] x [2, 18] of the
// plane z = 0: a gently curved crest 21 half-widths long, which the scan still holds straightened.
constexpr double kArcR = 24, kArcY = -14, kRidgeH = 0.5, kRidgeW = 1.0;
double crest_ridge(double x, double y) {
  const double v = (std::hypot(x, y - kArcY) - kArcR) / kRidgeW;
  return std::abs(v) < 1 ? kRidgeH * std::pow(1 - v * v, 3) : 0.0;
}

// The ridge's points, tracked from its crest (edits checked by tracking the edited points again).
struct RidgeCase {
  std::vector<Vec3> scan;
  Track track;
  std::size_t crest = 0; // a point of the scan nearest the crest, in the middle
};
RidgeCase ridge_case() {
  RidgeCase rc;
  ScanOptions o;
  o.points = 40000, o.noise = 0.005, o.seed = 61, o.with_normals = false;
  rc.scan = eigen_points(sample_surface(height_field(crest_ridge, -10, 10, 2, 18, 401, 321), o));
  const Vec3 top(0, kArcY + kArcR, kRidgeH);
  for (std::size_t i = 1; i < rc.scan.size(); ++i)
    if ((rc.scan[i] - top).norm() < (rc.scan[rc.crest] - top).norm()) rc.crest = i;
  rc.track = track_ridge(tree_of(rc.scan), rc.scan[rc.crest]);
  return rc;
}

} // namespace

TEST_CASE("deforming a tracked ridge: height, half-width, a wave, straightened", "[deform][ridge]") {
  static const RidgeCase rc = ridge_case(); // (once: Catch runs the case again for each section)
  REQUIRE(rc.track.type == TemplateType::ridge);
  REQUIRE(rc.track.steps.size() >= 15);
  const TrackPath path = track_path(rc.track, 8);
  // the edited scan tracked again from its point nearest `crest` (where the crest went)
  const auto retrack = [&](const std::vector<Vec3>& edited, const Vec3& crest) {
    std::size_t k = 0;
    for (std::size_t i = 1; i < edited.size(); ++i)
      if ((edited[i] - crest).norm() < (edited[k] - crest).norm()) k = i;
    return track_ridge(tree_of(edited), edited[k]);
  };
  const std::size_t mid = path.size() / 2;
  const Vec3 across = path.normals[mid].cross(path.frames[mid].tangent).normalized();
  // the refitted steps a few half-widths in from the ends (the edits fade in over two)
  const auto middle = [&](const Track& t) { return interior(t, 3.5 * kRidgeW); };

  SECTION("no change moves nothing") {
    CHECK(largest_move(rc.scan, deform(rc.scan, rc.track, {})) <= 1e-9);
    CHECK(largest_move(rc.scan, deform(rc.scan, rc.track,
                                       {Edit::scale("height", 1.0), Edit::scale("half_width", 1.0)})) <= 1e-9);
  }
  for (const auto& [name, factor] :
       {std::pair{"height", 1.6}, std::pair{"height", 0.4}, std::pair{"half_width", 1.4}}) {
    SECTION(std::string("scaled: ") + name + " x" + std::to_string(factor)) {
      const Track refit = retrack(deform(rc.scan, rc.track, {Edit::scale(name, factor)}), rc.scan[rc.crest]);
      const std::vector<TrackStep> in = middle(refit);
      REQUIRE(in.size() >= 8);
      double worst = 0, other = 0;
      const bool height = std::string(name) == "height";
      for (const TrackStep& s : in) {
        worst = std::max(worst, std::abs(s.value(name) / ((height ? kRidgeH : kRidgeW) * factor) - 1));
        other = std::max(other, std::abs(s.value(height ? "half_width" : "height") / (height ? kRidgeW : kRidgeH) - 1));
      }
      std::printf(
          "deform ridge track %s x%.1f: refit %zu steps (%zu inside), %s within %.2f%% of x%.1f, the other parameter "
          "within %.2f%%\n",
          name, factor, refit.steps.size(), in.size(), name, 100 * worst, factor, 100 * other);
      CHECK(worst <= 0.03);
      CHECK(other <= 0.03);
    }
  }
  SECTION("a wave, sideways in the base") {
    const double A = 0.6, lambda = 12;
    const std::vector<Vec3> edited = deform(rc.scan, rc.track, {Edit::wave(A, lambda)});
    const Track refit = retrack(edited, path.centers[mid] + A * std::sin(2 * M_PI * path.arc[mid] / lambda) * across +
                                            kRidgeH * path.normals[mid]);
    // the refitted crest's sideways offset from the fitted path, against A sin(2 pi s / lambda)
    double num = 0, den = 0, worst_z = 0, worst_h = 0;
    for (const TrackStep& s : middle(refit)) {
      const Foot f = foot_on(path, s.center);
      std::size_t i = 0;
      while (i + 1 < path.size() && path.arc[i + 1] < f.arc) ++i;
      const Vec3 across = path.normals[i].cross(path.frames[i].tangent).normalized();
      const double want = std::sin(2 * M_PI * f.arc / lambda);
      num += (s.center - path.centers[i]).dot(across) * want, den += want * want;
      worst_z = std::max(worst_z, std::abs(s.center.z()));
      worst_h = std::max(worst_h, std::abs(s.value("height") / kRidgeH - 1));
    }
    const double amplitude = num / den;
    std::printf(
        "deform ridge track wave (A %.2f, lambda %.1f): refit %zu steps, amplitude %.4f (%.2f%%), the crest's foot "
        "within %.4f of the base, "
        "height within %.2f%%\n",
        A, lambda, refit.steps.size(), amplitude, 100 * (amplitude / A - 1), worst_z, 100 * worst_h);
    CHECK(std::abs(amplitude / A - 1) <= 0.05);
    CHECK(worst_z <= 0.02);
    CHECK(worst_h <= 0.03);
  }
  SECTION("straightened") {
    const Track refit =
        retrack(deform(rc.scan, rc.track, {Edit::straighten()}),
                path.centers.front() + path.arc[mid] * path.frames.front().tangent + kRidgeH * path.normals.front());
    const std::vector<TrackStep> in = middle(refit);
    REQUIRE(in.size() >= 8);
    const Vec3 a = in.front().center, d = (in.back().center - a).normalized();
    double deviation = 0, worst_h = 0;
    for (const TrackStep& s : in) {
      deviation = std::max(deviation, ((s.center - a) - (s.center - a).dot(d) * d).norm());
      worst_h = std::max(worst_h, std::abs(s.value("height") / kRidgeH - 1));
    }
    std::printf(
        "deform ridge track straightened: refit %zu steps, length %.3f against %.3f (%.2f%%), largest deviation from a "
        "line %.4f w, height within %.2f%%\n",
        refit.steps.size(), refit.length, rc.track.length, 100 * (refit.length / rc.track.length - 1),
        deviation / kRidgeW, 100 * worst_h);
    INFO("stopped: " << refit.stop_detail << " / " << refit.stop_detail_back);
    CHECK(deviation <= 0.05 * kRidgeW);
    // as long as the fitted track, give or take its ends: the ridge is lowered about a half-width
    // past the path's ends (the old crest there goes) and raised as far past the new path's
    CHECK(refit.length >= 0.97 * rc.track.length);
    CHECK(refit.length <= rc.track.length + 2.5 * kRidgeW);
    CHECK(worst_h <= 0.03);
  }
  SECTION("a tube's parameter is refused, naming the ridge's") {
    CHECK_THROWS_WITH(deform(rc.scan, rc.track, {Edit::scale("radius", 2.0)}),
                      Catch::Contains("has no parameter 'radius'") && Catch::Contains("height, half_width"));
  }
}

namespace {

// Every parameter an edit takes, on scans of its type: the scan fitted, edited, refitted; the
// edited parameter's new value against the one asked (relative), the others against the first fit.
struct EditCase {
  std::string type;
  std::unique_ptr<FeatureTemplate> truth;
  double L = 12;
};

EditCase edit_case(int k, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  EditCase c;
  c.L = 10 + 6 * u(rng);
  const double L = c.L;
  const Pose pose =
      Pose::from_axes(Vec3(u(rng), u(rng), u(rng)), Vec3(0.3 * (u(rng) - 0.5), 0.3 * (u(rng) - 0.5), 1).normalized(),
                      Vec3(1, u(rng) - 0.5, 0));
  Patch patch;
  patch.center = pose.center, patch.reference = pose.axis(), patch.length_x = patch.length_y = L;
  // tall ones too: a height of up to a quarter of the patch (the edits' fall-off once stopped at a
  // quarter of it above the base, so that a tall bump's apex or a step's far level did not move)
  const double tall = k % 2 == 0 ? 0.1 : 0.22;
  switch (k % 4) {
    case 0:
      c.truth = std::make_unique<BumpTemplate>(BumpParams{pose, (tall + 0.05 * u(rng)) * L, 0.2 * L, 0.14 * L}, patch),
      c.type = "bump";
      break;
    case 1:
      c.truth = std::make_unique<RidgeTemplate>(RidgeParams{pose, (tall + 0.05 * u(rng)) * L, 0.12 * L}, patch),
      c.type = "ridge";
      break;
    case 2:
      c.truth = std::make_unique<StepTemplate>(StepParams{pose, (tall + 0.05 * u(rng)) * L, 0.1 * L}, patch),
      c.type = "step";
      break;
    default:
      c.truth = std::make_unique<HoleTemplate>(HoleParams{pose, 0.18 * L, 0.13 * L, k % 8 == 3 ? 0.0 : 0.1 * L}, patch),
      c.type = "hole";
  }
  return c;
}

} // namespace

TEST_CASE("every parameter an edit takes does what it says, checked by refitting; what it cannot do is refused",
          "[deform][refit]") {
  // bumps, ridges, steps of heights 0.1 to 0.27 of their patch, holes in sheets and through
  // plates; each parameter scaled by 0.7 and 1.4: the refitted value (inside the patch's fall-off
  // bands, where the edit holds in full) within 1% of the one asked, the others within 1% of the
  // first fit, or the edit refused saying why; a sheet's depth and a chamfer refused
  std::mt19937 rng(20261224);
  const auto every = ffit::test::suite_every();
  int checked = 0, refused = 0;
  for (int k = 0; k < 8; ++k) {
    const EditCase c = edit_case(k, rng);
    if (static_cast<std::size_t>(k) % every != 0) continue;
    ScanOptions o;
    o.points = 12000, o.noise = 0.002 * c.L, o.seed = 40 + static_cast<unsigned>(k), o.with_normals = false;
    const Geometry g = sample_template(*c.truth, o, 120);
    const std::vector<Vec3> scan = eigen_points(g);
    const TemplateType type = c.truth->type();
    const FitResult fit = fit_template(prepare_region(g, "scan"), type);
    REQUIRE(fit.found);
    const std::vector<std::string> names = fit.fitted->parameter_names();
    const Eigen::VectorXd q0 = fit.fitted->parameters();
    for (const ParameterSpec& spec : fit.fitted->kind().intrinsics()) {
      const auto at = static_cast<Eigen::Index>(std::find(names.begin(), names.end(), spec.name) - names.begin());
      if (spec.name == "chamfer" || (spec.name == "depth" && q0[at] == 0)) {
        INFO("a " << c.type << "'s " << spec.name << " of " << q0[at]);
        CHECK_THROWS_AS(deform(scan, *fit.fitted, {Edit::scale(spec.name, 1.4)}), InvalidArgument);
        continue;
      }
      for (double factor : {0.7, 1.4}) {
        INFO("case " << k << ": a " << c.type << "'s " << spec.name << " " << q0[at] << " x" << factor);
        std::vector<Vec3> edited;
        try {
          edited = deform(scan, *fit.fitted, {Edit::scale(spec.name, factor)});
        } catch (const InvalidArgument& e) { // (refused, saying why: a hole that would fold its plate)
          INFO("refused: " << e.what());
          CHECK(std::string(e.what()).find("cannot") != std::string::npos);
          ++refused;
          continue;
        }
        // refitted where the edit holds in full: the patch inside its fall-off bands
        const Patch& patch = *fit.fitted->base_patch();
        const PatchFrame frame = patch_frame(patch, fit.fitted->pose());
        Geometry eg;
        for (const Vec3& p : edited) {
          const Vec3 d = p - frame.c;
          if (std::abs(d.dot(frame.e1)) <= 0.34 * patch.length_x && std::abs(d.dot(frame.e2)) <= 0.34 * patch.length_y)
            eg.points.push_back(to_point(p));
        }
        const FitResult refit = fit_template(prepare_region(eg, "edited"), type);
        INFO("refit: " << refit.failure);
        REQUIRE(refit.found);
        const Eigen::VectorXd q = refit.fitted->parameters();
        Eigen::VectorXd want = q0;
        want[at] *= factor;
        // (a bump's or hole's radii keep their order: a >= b)
        const auto ru = std::find(names.begin(), names.end(), "radius_u"),
                   rv = std::find(names.begin(), names.end(), "radius_v");
        if (ru != names.end() && rv != names.end() && want[ru - names.begin()] < want[rv - names.begin()])
          std::swap(want[ru - names.begin()], want[rv - names.begin()]);
        for (const ParameterSpec& other : fit.fitted->kind().intrinsics()) {
          const auto j = static_cast<Eigen::Index>(std::find(names.begin(), names.end(), other.name) - names.begin());
          if (other.name == "chamfer" || std::abs(want[j]) < 1e-9) continue;
          INFO(other.name << ": " << q[j] << " against " << want[j]);
          CHECK(std::abs(q[j] / want[j] - 1) <= 0.01);
        }
        ++checked;
      }
    }
  }
  std::printf("\nedits refitted: %d, refused: %d\n", checked, refused);
  CHECK(refused <= checked / 4);
}
