// extend/: Algorithm 2 on generated tubes with known centerline and radius.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "ffit/distance/distance.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/mesh_check.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"

using namespace ffit;

namespace {

// Where p projects on the polyline `c` (closed: the last point joins the first): the distance
// and the arc length of the foot from c[0].
struct OnCurve {
  double distance = 0, arc = 0;
};
OnCurve project(const std::vector<Vec3>& c, bool closed, const Vec3& p) {
  OnCurve best{std::numeric_limits<double>::infinity(), 0};
  double arc = 0;
  const std::size_t segments = closed ? c.size() : c.size() - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const Vec3 a = c[i], b = c[(i + 1) % c.size()];
    const double len = (b - a).norm();
    const double t = std::clamp((p - a).dot(b - a) / (len * len), 0.0, 1.0);
    const double d = (a + t * (b - a) - p).norm();
    if (d < best.distance) best = {d, arc + t * len};
    arc += len;
  }
  return best;
}

double polyline_length(const std::vector<Vec3>& c, bool closed) {
  double L = 0;
  for (std::size_t i = 0; i + 1 < c.size(); ++i) L += (c[i + 1] - c[i]).norm();
  return closed ? L + (c.front() - c.back()).norm() : L;
}

// linear against bspline on one curved path: the bspline estimator predicts the next center
// better, so its refits (warm-started BFGS) need fewer iterations.
struct EstimatorComparison {
  double iterations[2] = {0, 0}, prediction[2] = {0, 0}; // means per step, [linear, bspline]
  void add(Estimator e, const Track& t) {
    const int k = e == Estimator::bspline;
    for (const TrackStep& s : t.steps) iterations[k] += s.iterations, prediction[k] += s.prediction_error;
    iterations[k] /= static_cast<double>(t.steps.size());
    prediction[k] /= static_cast<double>(t.steps.size());
  }
  void check() const {
    CHECK(prediction[1] < 0.7 * prediction[0]);
    CHECK(iterations[1] < iterations[0]);
  }
};

PointSetDistance scan_of(const std::vector<Vec3>& centerline, bool closed, double radius, std::size_t points,
                         double noise, unsigned seed) {
  ScanOptions o;
  o.points = points, o.noise = noise, o.seed = seed, o.with_normals = false;
  const Geometry g =
      sample_surface(sweep_circle(centerline, std::vector<double>(centerline.size(), radius), closed, 48), o);
  return PointSetDistance(g.points);
}

// The unit normal of face f of a mesh (by its first three vertices).
Vec3 face_normal(const Mesh& m, Mesh::Face_index f) {
  std::vector<Vec3> v;
  for (Mesh::Vertex_index x : m.vertices_around_face(m.halfedge(f))) v.push_back(to_eigen(m.point(x)));
  return (v[1] - v[0]).cross(v[2] - v[0]).normalized();
}
Vec3 face_centroid(const Mesh& m, Mesh::Face_index f) {
  Vec3 c = Vec3::Zero();
  int k = 0;
  for (Mesh::Vertex_index x : m.vertices_around_face(m.halfedge(f))) c += to_eigen(m.point(x)), ++k;
  return c / k;
}

// The swept surface of a tube track against the true tube: MDHD both ways (the truth cut to the
// stretch the track covers), faces pointing away from the true centerline (a closed figure eight:
// away from its crossing).
struct SweptVsTruth {
  double to_truth = 0, from_truth = 0;
  std::size_t inward_faces = 0;
};
SweptVsTruth compare_tube(const Mesh& swept, const std::vector<Vec3>& c, bool closed, double r, const Track& t) {
  SweptVsTruth out;
  const Mesh truth = sweep_circle(c, std::vector<double>(c.size(), r), closed, 64);
  out.to_truth = mdhd(swept, MeshDistance(truth));
  // the true tube between the arcs of the track's end centers
  std::vector<Vec3> covered;
  if (closed) {
    covered = c;
  } else {
    const double a0 = project(c, false, t.steps.front().center).arc, a1 = project(c, false, t.steps.back().center).arc;
    double arc = 0;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (i > 0) arc += (c[i] - c[i - 1]).norm();
      if (arc >= a0 && arc <= a1) covered.push_back(c[i]);
    }
  }
  out.from_truth = mdhd(sweep_circle(covered, std::vector<double>(covered.size(), r), closed, 64), MeshDistance(swept));
  for (Mesh::Face_index f : swept.faces()) {
    const Vec3 p = face_centroid(swept, f);
    if (closed && p.norm() < 3 * r)
      continue; // at the figure eight's crossing the nearest centerline may be the other branch's
    std::size_t nearest = 0;
    for (std::size_t i = 1; i < c.size(); ++i)
      if ((c[i] - p).squaredNorm() < (c[nearest] - p).squaredNorm()) nearest = i;
    out.inward_faces += face_normal(swept, f).dot(p - c[nearest]) <= 0;
  }
  return out;
}

} // namespace

TEST_CASE("swept surfaces: one oriented mesh through the instances, near the true tube", "[extend][tube][sweep]") {
  const double r = 1.0;
  SECTION("helix: open, no self-intersections") {
    const std::vector<Vec3> c = helix_centerline(5, 6, 2, 800);
    const PointSetDistance data = scan_of(c, false, r, 30000, 0.01 * r, 11);
    const Track t = track_tube(data, c[400] + r * any_perpendicular((c[401] - c[399]).normalized()));
    const Mesh swept = swept_surface(t);
    const SurfaceCheck check = check_surface(swept);
    const SweptVsTruth cmp = compare_tube(swept, c, false, r, t);
    std::printf(
        "swept helix: %zu faces, MDHD to the true tube %.4f r, from it %.4f r, %zu self-intersections, %zu boundary "
        "loops, %zu inward faces\n",
        static_cast<std::size_t>(swept.number_of_faces()), cmp.to_truth / r, cmp.from_truth / r,
        check.self_intersections, check.boundary_loops, cmp.inward_faces);
    CHECK(check.ok());
    CHECK(check.boundary_loops == 2);
    CHECK(cmp.inward_faces == 0);
    CHECK(cmp.to_truth < 0.03 * r);
    CHECK(cmp.from_truth < 0.03 * r);
  }
  SECTION("figure eight: a closed ring, outward, intersecting itself only where the data does") {
    const std::vector<Vec3> c = figure_eight_centerline(10, 0.5, 1200);
    const PointSetDistance data = scan_of(c, true, r, 40000, 0.01 * r, 12);
    const Track t = track_tube(data, c[300] + Vec3(r, 0, 0));
    REQUIRE(t.closed);
    const Mesh swept = swept_surface(t);
    const SurfaceCheck check = check_surface(swept);
    const SweptVsTruth cmp = compare_tube(swept, c, true, r, t);
    // the data's two branches overlap within a few radii of the crossing, at the origin
    std::size_t far_from_crossing = 0;
    for (const auto& pair : check.intersecting_faces)
      for (std::size_t f : pair)
        far_from_crossing += face_centroid(swept, Mesh::Face_index(static_cast<Mesh::size_type>(f))).norm() > 3 * r;
    std::printf(
        "swept figure eight: %zu faces, MDHD to the true tube %.4f r, from it %.4f r, %zu self-intersections (%zu "
        "faces of them beyond 3 r of the crossing), "
        "closed %d, outward %d, %zu inward faces\n",
        static_cast<std::size_t>(swept.number_of_faces()), cmp.to_truth / r, cmp.from_truth / r,
        check.self_intersections, far_from_crossing, check.closed(), check.outward_oriented, cmp.inward_faces);
    CHECK(check.valid);
    CHECK(check.degenerate_faces == 0);
    CHECK(check.closed());
    CHECK(check.outward_oriented);
    CHECK(check.self_intersections > 0); // the data meets itself at the crossing: so does the surface
    CHECK(far_from_crossing == 0);
    CHECK(cmp.inward_faces == 0);
    CHECK(cmp.to_truth < 0.03 * r);
    CHECK(cmp.from_truth < 0.03 * r);
  }
}

TEST_CASE("tracking a helix tube from a point on its wall", "[extend][tube]") {
  const double r = 1.0;
  const std::vector<Vec3> c = helix_centerline(5, 6, 2, 800);
  const PointSetDistance data = scan_of(c, false, r, 30000, 0.01 * r, 11);
  const double L = polyline_length(c, false);
  // a point on the wall, half way along
  const Vec3 mid = c[400], tangent = (c[401] - c[399]).normalized();
  const Vec3 start = mid + r * any_perpendicular(tangent);
  EstimatorComparison cmp;
  for (Estimator e : {Estimator::linear, Estimator::bspline}) {
    TrackOptions o;
    o.estimator = e;
    const Track t = track_tube(data, start, o);
    double worst_center = 0, worst_radius = 0;
    bool monotone = true;
    double previous = -1;
    for (const TrackStep& s : t.steps) {
      const OnCurve on = project(c, false, s.center);
      worst_center = std::max(worst_center, on.distance);
      worst_radius = std::max(worst_radius, std::abs(s.value("radius") / r - 1));
      monotone = monotone && on.arc > previous;
      previous = on.arc;
    }
    const double covered =
        (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    cmp.add(e, t);
    std::printf(
        "helix, %-7s: %zu steps, %.1f iterations a step, prediction off by %.3f r, center within %.3f r, radius within "
        "%.2f%%, covers %.1f%%, %.0f ms; stopped: %s / %s\n",
        to_string(e).c_str(), t.steps.size(), cmp.iterations[e == Estimator::bspline],
        cmp.prediction[e == Estimator::bspline] / r, worst_center / r, 100 * worst_radius, 100 * covered,
        1e3 * t.time_s, to_string(t.stopped_because).c_str(), to_string(t.stopped_back).c_str());
    CHECK(worst_center <= 0.05 * r);
    CHECK(worst_radius <= 0.03);
    CHECK(monotone);
    CHECK(covered >= 0.95);
    CHECK(t.stopped_because == TrackStop::left_region);
    CHECK(t.stopped_back == TrackStop::left_region);
    CHECK_FALSE(t.closed);
    CHECK(t.branches.empty()); // (followed by default: one track, no branch found)
  }
  cmp.check();
}

TEST_CASE("tracking a figure-eight tube straight through the crossing where it meets itself",
          "[extend][tube][crossing]") {
  const double r = 1.0;
  const std::vector<Vec3> c = figure_eight_centerline(10, 0.5, 1200); // lobes 0.5 r apart at the crossing
  const PointSetDistance data = scan_of(c, true, r, 40000, 0.01 * r, 12);
  const double L = polyline_length(c, true);
  const Vec3 start = c[300] + Vec3(r, 0, 0); // on the wall at the far end of a lobe
  EstimatorComparison cmp;
  for (Estimator e : {Estimator::linear, Estimator::bspline}) {
    TrackOptions o;
    o.estimator = e;
    const Track t = track_tube(data, start, o);
    double worst_center = 0, worst_radius = 0, travelled = 0, sense = 0;
    bool monotone = true;
    for (std::size_t i = 0; i < t.steps.size(); ++i) {
      const OnCurve on = project(c, true, t.steps[i].center);
      worst_center = std::max(worst_center, on.distance);
      worst_radius = std::max(worst_radius, std::abs(t.steps[i].value("radius") / r - 1));
      if (i > 0) {
        double advance = on.arc - project(c, true, t.steps[i - 1].center).arc;
        if (advance < -L / 2) advance += L; // across the curve's seam
        if (advance > L / 2) advance -= L;
        if (sense == 0) sense = advance > 0 ? 1 : -1; // the loop is tracked either way round
        advance *= sense;
        monotone = monotone && advance > 0 && advance < 3 * t.step; // no jump to the other branch
        travelled += advance;
      }
    }
    cmp.add(e, t);
    std::printf(
        "figure eight, %-7s: %zu steps, %.1f iterations a step, prediction off by %.3f r, center within %.3f r, radius "
        "within %.2f%%, covers %.1f%%, %.0f ms; stopped: %s\n",
        to_string(e).c_str(), t.steps.size(), cmp.iterations[e == Estimator::bspline],
        cmp.prediction[e == Estimator::bspline] / r, worst_center / r, 100 * worst_radius,
        100 * (travelled + t.step) / L, 1e3 * t.time_s, to_string(t.stopped_because).c_str());
    CHECK(t.closed);
    CHECK(t.stopped_because == TrackStop::closed_loop);
    CHECK(t.branches.empty());
    CHECK(monotone);
    CHECK(worst_center <= 0.05 * r);
    CHECK(worst_radius <= 0.03);
    CHECK(travelled >= 0.95 * L - t.step);
  }
  cmp.check();
}

TEST_CASE("tracking a tube whose radius varies, and a noisy tube with 30% of its surface missing in patches",
          "[extend][tube]") {
  const std::vector<Vec3> c = helix_centerline(6, 8, 1.5, 900);
  const double L = polyline_length(c, false);
  SECTION("radius varying along the tube") {
    std::vector<double> radii;
    for (std::size_t i = 0; i < c.size(); ++i)
      radii.push_back(1.0 + 0.3 * std::sin(2 * M_PI * 2.0 * static_cast<double>(i) / c.size()));
    ScanOptions o;
    o.points = 40000, o.noise = 0.01, o.seed = 21, o.with_normals = false;
    const PointSetDistance data(sample_surface(sweep_circle(c, radii, false, 48), o).points);
    const Track t = track_tube(data, c[450] + radii[450] * any_perpendicular((c[451] - c[449]).normalized()));
    double worst_center = 0, worst_radius = 0;
    for (const TrackStep& s : t.steps) {
      // the truth at the nearest centerline sample
      std::size_t nearest = 0;
      for (std::size_t i = 1; i < c.size(); ++i)
        if ((c[i] - s.center).norm() < (c[nearest] - s.center).norm()) nearest = i;
      worst_center = std::max(worst_center, project(c, false, s.center).distance / radii[nearest]);
      worst_radius = std::max(worst_radius, std::abs(s.value("radius") / radii[nearest] - 1));
    }
    const double covered =
        (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    std::printf(
        "varying radius: %zu steps, center within %.3f r, radius within %.2f%%, covers %.1f%%; stopped: %s / %s\n",
        t.steps.size(), worst_center, 100 * worst_radius, 100 * covered, to_string(t.stopped_because).c_str(),
        to_string(t.stopped_back).c_str());
    CHECK(worst_center <= 0.05);
    CHECK(worst_radius <= 0.03);
    CHECK(covered >= 0.95);
  }
  SECTION("noise 3% of the radius, 30% missing in patches") {
    ScanOptions o;
    o.points = 40000, o.noise = 0.03, o.seed = 22, o.with_normals = false;
    // patches about a radius across
    o.missing = [](const Vec3& p) {
      return std::sin(2.6 * p.x() + 0.7) * std::sin(2.2 * p.y() + 0.3) * std::sin(1.8 * p.z() + 1.1) > 0.12;
    };
    const Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 48), o);
    const double missing = 1 - static_cast<double>(g.points.size()) / 40000;
    const PointSetDistance data(g.points);
    const Track t = track_tube(data, c[450] + any_perpendicular((c[451] - c[449]).normalized()));
    double worst_center = 0, worst_radius = 0;
    for (const TrackStep& s : t.steps) {
      worst_center = std::max(worst_center, project(c, false, s.center).distance);
      worst_radius = std::max(worst_radius, std::abs(s.value("radius") - 1));
    }
    const double covered =
        (project(c, false, t.steps.back().center).arc - project(c, false, t.steps.front().center).arc) / L;
    std::printf(
        "30%% missing (%.0f%% dropped), noise 3%%: %zu steps, center within %.3f r, radius within %.2f%%, covers "
        "%.1f%%; stopped: %s / %s\n",
        100 * missing, t.steps.size(), worst_center, 100 * worst_radius, 100 * covered,
        to_string(t.stopped_because).c_str(), to_string(t.stopped_back).c_str());
    CHECK(missing > 0.25);
    CHECK(missing < 0.35);
    CHECK(worst_center <= 0.05);
    CHECK(worst_radius <= 0.03);
    CHECK(covered >= 0.95);
  }
}

namespace {

// A ridge along the arc of radius 10 about the origin, h phi(|rho - 10| / w) over the rectangle
// [-9, 9] x [2, 12]: the crest runs from (-9, 4.36) over (0, 10) to (9, 4.36).
constexpr double arc_radius = 10, ridge_h = 0.5, ridge_w = 1.0;
double arc_ridge(double x, double y) {
  const double t = std::abs(std::hypot(x, y) - arc_radius) / ridge_w;
  return t < 1 ? ridge_h * std::pow(1 - t * t, 3) : 0.0;
}
const double arc_begin = std::acos(0.9), arc_end = M_PI - std::acos(0.9); // where the crest meets x = +-9

} // namespace

TEST_CASE("tracking a curved ridge of a surface from a point on its crest", "[extend][ridge]") {
  const Mesh surface = height_field(arc_ridge, -9, 9, 2, 12, 361, 201);
  ScanOptions so;
  so.points = 30000, so.noise = 0.01 * ridge_w, so.seed = 31, so.with_normals = false;
  const PointSetDistance data(sample_surface(surface, so).points);
  const double L = arc_radius * (arc_end - arc_begin);
  EstimatorComparison cmp;
  for (Estimator e : {Estimator::linear, Estimator::bspline}) {
    TrackOptions o;
    o.estimator = e;
    const Track t = track_ridge(data, Vec3(0.3, arc_radius, ridge_h), o);
    REQUIRE(t.type == TemplateType::ridge);
    REQUIRE(t.steps.size() >= 10);
    double worst_center = 0, worst_h = 0, worst_w = 0, worst_normal = 0, iterations = 0, predicted = 0, previous = -1;
    bool monotone = true;
    for (const TrackStep& s : t.steps) {
      // the center on the crest's base: radius 10 in the plane z = 0; the angle decreases along +x
      worst_center =
          std::max(worst_center, std::hypot(std::hypot(s.center.x(), s.center.y()) - arc_radius, s.center.z()));
      worst_h = std::max(worst_h, std::abs(s.value("height") / ridge_h - 1));
      worst_w = std::max(worst_w, std::abs(s.value("half_width") / ridge_w - 1));
      worst_normal = std::max(worst_normal, std::acos(std::min(1.0, std::abs(s.normal().z()))));
      const double arc = arc_radius * (arc_end - std::atan2(s.center.y(), s.center.x()));
      monotone = monotone && (previous < 0 || arc > previous);
      previous = arc;
      iterations += s.iterations;
      predicted += s.prediction_error;
    }
    const auto arc_of = [](const Vec3& p) { return arc_radius * (arc_end - std::atan2(p.y(), p.x())); };
    // the steps may run either way along the arc; each instance spans a step (docs/templates.md), so
    // the track covers the arc between its end centers and half a step beyond each
    const double a0 = arc_of(t.steps.front().center), a1 = arc_of(t.steps.back().center);
    const double covered = (std::abs(a1 - a0) + t.step) / L;
    if (!monotone) { // tracked the other way: decreasing throughout?
      monotone = true;
      for (std::size_t i = 1; i < t.steps.size(); ++i)
        monotone = monotone && arc_of(t.steps[i].center) < arc_of(t.steps[i - 1].center);
    }
    const double n = static_cast<double>(t.steps.size());
    cmp.add(e, t);
    std::printf(
        "curved ridge, %-7s: %zu steps, %.1f iterations a step, prediction off by %.3f w, center within %.3f w, height "
        "within %.2f%%, "
        "half-width within %.2f%%, normal within %.2f deg, covers %.1f%%, %.0f ms; stopped: %s / %s\n",
        to_string(e).c_str(), t.steps.size(), iterations / n, predicted / n / ridge_w, worst_center / ridge_w,
        100 * worst_h, 100 * worst_w, worst_normal * 180 / M_PI, 100 * covered, 1e3 * t.time_s,
        to_string(t.stopped_because).c_str(), to_string(t.stopped_back).c_str());
    CHECK(worst_center <= 0.05 * ridge_w);
    CHECK(worst_h <= 0.03);
    CHECK(worst_w <= 0.03);
    CHECK(monotone);
    CHECK(covered >= 0.95);
    CHECK(t.stopped_because == TrackStop::left_region);
    CHECK(t.stopped_back == TrackStop::left_region);
    if (e == Estimator::bspline) {
      // the swept strip against the truth: the surface itself, and the true strip over the arc covered
      const Mesh strip = swept_surface(t);
      const SurfaceCheck check = check_surface(strip);
      std::size_t downward = 0;
      for (Mesh::Face_index f : strip.faces()) downward += face_normal(strip, f).z() <= 0;
      Track truth = t;
      for (TrackStep& s : truth.steps) {
        const double a = std::atan2(s.center.y(), s.center.x());
        s.center = arc_radius * Vec3(std::cos(a), std::sin(a), 0);
        auto ridge = std::make_shared<RidgeTemplate>(dynamic_cast<const RidgeTemplate&>(*s.instance));
        ridge->params = RidgeParams{Pose::from_axes(s.center, Vec3::UnitZ(), s.axis), ridge_h, ridge_w};
        s.instance = ridge;
      }
      // (the strip reaches 1.5 w across: past the scan's border at its ends, so the truth is the
      // same ridge over a larger rectangle)
      const Mesh wider = height_field(arc_ridge, -12, 12, 0, 13, 481, 261);
      const double to_truth = mdhd(strip, MeshDistance(wider)),
                   from_truth = mdhd(swept_surface(truth), MeshDistance(strip));
      std::printf(
          "swept ridge: %zu faces, MDHD to the true surface %.4f w, from the true strip %.4f w, %zu "
          "self-intersections, %zu faces facing down\n",
          static_cast<std::size_t>(strip.number_of_faces()), to_truth / ridge_w, from_truth / ridge_w,
          check.self_intersections, downward);
      CHECK(check.ok());
      CHECK(check.boundary_loops == 1);
      CHECK(downward == 0);
      CHECK(to_truth < 0.03 * ridge_w);
      CHECK(from_truth < 0.03 * ridge_w);
    }
  }
  cmp.check();
}

TEST_CASE("tracking survives duplicated points, and a track that cannot close ahead closes from behind",
          "[extend][tube]") {
  SECTION("every point twice (an unwelded mesh): the spacing is still the points'") {
    const std::vector<Vec3> c = helix_centerline(5, 6, 2, 800);
    ScanOptions o;
    o.points = 15000, o.noise = 0.01, o.seed = 13, o.with_normals = false;
    Geometry g = sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 48), o);
    const std::size_t n = g.points.size();
    for (std::size_t i = 0; i < n; ++i) g.points.push_back(g.points[i]);
    const Track t = track_tube(PointSetDistance(g.points), to_eigen(g.points[0]));
    CHECK(t.steps.size() > 60);
    CHECK(t.stopped_because == TrackStop::left_region);
  }
  SECTION("short steps on the bundled figure eight: the way ahead stops at the crossing, the way back meets it") {
    const Geometry g = read_geometry(std::string(FFIT_DATA_DIR) + "/samples/figure-eight-tube.off");
    TrackOptions o;
    o.step = 0.2;
    const Track t = track_tube(PointSetDistance(g.points), Vec3(17, 0, 0), o);
    const double L = polyline_length(figure_eight_centerline(16, 0.5, 4000), true);
    std::printf("figure eight, step 0.2 r: %zu steps, length %.1f of %.1f, closed %d; stopped: %s / %s\n",
                t.steps.size(), t.length, L, t.closed, to_string(t.stopped_because).c_str(),
                to_string(t.stopped_back).c_str());
    CHECK(t.closed);
    CHECK(t.length < 1.02 * L); // no stretch tracked twice
    CHECK(t.length > 0.98 * L);
  }
}
