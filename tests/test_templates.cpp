// templates/: the definitions of docs/templates.md, the parameter derivatives, digitizing.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "ffit/kernel/error.h"
#include "ffit/kernel/mesh_check.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/parameters.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "ffit/templates/templates.h"
#include "ffit/templates/tube.h"
#include "support.h"

using namespace ffit;

namespace {

Pose tilted_pose(const Vec3& center = Vec3(0.3, -0.2, 1.0)) {
  return Pose::from_axes(center, Vec3(0.15, -0.1, 1).normalized(), Vec3(1, 0.6, 0));
}

Patch patch_around(const Vec3& center, double L) {
  Patch p;
  p.center = center + Vec3(0.4, 0.1, 0); // the feature is not at the patch center
  p.reference = Vec3(1, 0, 0);
  p.length_x = L;
  p.length_y = 0.8 * L;
  return p;
}

// Central finite differences of point(sample) against the analytic (AD) Jacobian, every third sample.
void check_jacobian(const FeatureTemplate& tmpl, const Layout& layout) {
  const test::PointJacobianCheck c = test::check_point_jacobian(tmpl, {&layout.inner, &layout.outer}, 3);
  REQUIRE(c.columns_ok);
  REQUIRE(c.value_gap < 1e-12);
  INFO(tmpl.name() << ": worst relative difference " << c.worst << ", " << c.where);
  CHECK(c.worst < 1e-5);
}

double max_height(const Mesh& mesh, const Pose& pose) {
  double h = -1e300;
  for (auto v : mesh.vertices()) h = std::max(h, pose.to_local(to_eigen(mesh.point(v))).z());
  return h;
}

// Every face normal of `mesh` points to the side of `normal` (a flat or height-field part).
bool faces_point_along(const Mesh& mesh, const Vec3& normal) {
  for (auto f : mesh.faces()) {
    std::vector<Vec3> p;
    for (auto v : vertices_around_face(mesh.halfedge(f), mesh)) p.push_back(to_eigen(mesh.point(v)));
    if ((p[1] - p[0]).cross(p[2] - p[0]).dot(normal) <= 0) return false;
  }
  return true;
}

// One template of each type, tilted, off the patch center.
struct FourTemplates {
  BumpTemplate bump;
  RidgeTemplate ridge;
  HoleTemplate hole;
  TubeTemplate tube;
};

FourTemplates four_templates() {
  const Pose pose = tilted_pose();
  const Patch patch = patch_around(pose.center, 6);
  FourTemplates x;
  x.bump = BumpTemplate(BumpParams{pose, 0.6, 1.7, 1.1}, patch);
  x.ridge = RidgeTemplate(RidgeParams{pose, 0.5, 0.8}, patch);
  x.hole = HoleTemplate(HoleParams{pose, 1.2, 0.7, 0.4, 0.13},
                        patch); // (the chamfer ends between two rows of the wall: at a row, the points bend there)
  x.tube = TubeTemplate(TubeParams{pose, 0.4}, 1.0);
  return x;
}

} // namespace

TEST_CASE("the profile is (1 - t^2)^3 inside and 0 outside", "[templates]") {
  CHECK(profile(0) == 1);
  CHECK(profile(0.5) == Approx(std::pow(0.75, 3)));
  CHECK(profile(-0.5) == profile(0.5));
  CHECK(profile(1) == 0);
  CHECK(profile(1.5) == 0);
}

TEST_CASE("bump: apex at center + height * normal, footprint meets the base at its radii", "[templates][bump]") {
  BumpParams p;
  p.pose = tilted_pose();
  p.height = 0.7, p.radius_u = 2.0, p.radius_v = 1.2;
  const BumpTemplate bump(p, patch_around(p.pose.center, 8));
  const PatchFrame f = patch_frame(bump.patch, p.pose);
  auto at_local = [&](double x, double y) { // the sample whose base point is o + x u + y v
    const Vec3 base = p.pose.center + x * p.pose.axis() + y * p.pose.v() - f.c;
    return bump.point(Sample{0, base.dot(f.e1), base.dot(f.e2), 0});
  };
  CHECK((at_local(0, 0) - (p.pose.center + 0.7 * p.pose.normal())).norm() < 1e-12);
  for (double s : {-1.0, 1.0}) {
    CHECK(p.pose.to_local(at_local(s * 2.0, 0)).z() == Approx(0).margin(1e-12));
    CHECK(p.pose.to_local(at_local(0, s * 1.2)).z() == Approx(0).margin(1e-12));
    CHECK(p.pose.to_local(at_local(s * 1.99, 0)).z() > 0);
    CHECK(p.pose.to_local(at_local(0, s * 1.19)).z() > 0);
    CHECK(p.pose.to_local(at_local(s * 2.5, s * 1.5)).z() == Approx(0).margin(1e-12));
  }
  // half way out along the axis: h * phi(1/2)
  CHECK(p.pose.to_local(at_local(1.0, 0)).z() == Approx(0.7 * profile(0.5)));
}

TEST_CASE("ridge: the same cross-section at every x, zero beyond the half width", "[templates][ridge]") {
  RidgeParams p;
  p.pose = tilted_pose();
  p.height = -0.4, p.half_width = 0.9; // a groove
  const RidgeTemplate ridge(p, patch_around(p.pose.center, 8));
  const PatchFrame f = patch_frame(ridge.patch, p.pose);
  auto z_at = [&](double x, double y) {
    const Vec3 base = p.pose.center + x * p.pose.axis() + y * p.pose.v() - f.c;
    return p.pose.to_local(ridge.point(Sample{0, base.dot(f.e1), base.dot(f.e2), 0})).z();
  };
  for (double x : {-2.0, 0.0, 1.5}) {
    CHECK(z_at(x, 0) == Approx(-0.4));
    CHECK(z_at(x, 0.45) == Approx(-0.4 * profile(0.5)));
    CHECK(z_at(x, 0.9) == Approx(0).margin(1e-12));
    CHECK(z_at(x, -1.2) == Approx(0).margin(1e-12));
  }
}

TEST_CASE("hole: T^O is the disk of the hole's radii, T^I's rim lies on the ellipse", "[templates][hole]") {
  HoleParams p;
  p.pose = tilted_pose();
  p.radius_u = 1.5, p.radius_v = 0.8, p.depth = 0.5;
  const HoleTemplate hole(p, patch_around(p.pose.center, 8));
  const Digitized d = hole.digitize(12);
  auto ellipse = [&](const Vec3& world) {
    const Vec3 l = p.pose.to_local(world);
    return std::pow(l.x() / 1.5, 2) + std::pow(l.y() / 0.8, 2);
  };
  double outer_max = 0;
  for (auto v : d.outer.vertices()) {
    const Vec3 l = p.pose.to_local(to_eigen(d.outer.point(v)));
    CHECK(l.z() == Approx(0).margin(1e-12));
    outer_max = std::max(outer_max, ellipse(to_eigen(d.outer.point(v))));
  }
  CHECK(outer_max == Approx(1).epsilon(1e-12)); // the disk reaches the rim exactly
  std::size_t rim = 0, wall_bottom = 0;
  for (std::size_t i = 0; i < d.layout.inner.samples.size(); ++i) {
    const Sample& s = d.layout.inner.samples[i];
    const Vec3 x = hole.point(s);
    const Vec3 l = p.pose.to_local(x);
    if (s.w == 0) { // rim of the ring (and top of the wall)
      CHECK(ellipse(x) == Approx(1).epsilon(1e-12));
      ++rim;
    }
    if (s.piece == 0) CHECK(l.z() == Approx(0).margin(1e-12)); // the plate's top is the base plane
    if (s.piece == 1 && s.w == 1) {
      CHECK(l.z() == Approx(-0.5));
      CHECK(ellipse(x - l.z() * p.pose.normal()) == Approx(1).epsilon(1e-12));
      ++wall_bottom;
    }
    if (s.piece == 0 && s.w == 1) CHECK(ellipse(x) > 1.0); // the patch boundary is outside the hole
  }
  CHECK(rim == 4 * 11);
  CHECK(wall_bottom == 4 * 11);
  // a hole in a sheet has no wall
  HoleParams sheet = p;
  sheet.depth = 0;
  const Digitized thin = HoleTemplate(sheet, hole.patch).digitize(12);
  CHECK(thin.inner.number_of_vertices() == 4 * 11 * 12);
}

TEST_CASE("tube: an elliptic section's distances against the ellipse's, its canonical form", "[templates][tube]") {
  // aspects 1.2 to 2.5; points within 0.3 b of the wall at every angle, and the axis itself
  for (const double aspect : {1.2, 1.6, 2.5}) {
    const double a = 1.5, b = a / aspect;
    const Pose pose = tilted_pose(Vec3(0.5, 2, -1));
    const TubeTemplate tube(TubeParams{pose, a, b}, 2.0);
    // the ellipse densely: y = b cos t along v, z = a sin t along n
    std::vector<Eigen::Vector2d> ellipse;
    for (int k = 0; k < 20000; ++k)
      ellipse.emplace_back(b * std::cos(2 * M_PI * k / 20000), a * std::sin(2 * M_PI * k / 20000));
    std::vector<Vec3> pts;
    std::vector<double> truth;
    for (int k = 0; k < 48; ++k)
      for (const double off : {-0.3, -0.1, -0.02, 0.0, 0.02, 0.1, 0.3}) {
        const double t = 2 * M_PI * (k + 0.37) / 48;
        const Eigen::Vector2d on(b * std::cos(t), a * std::sin(t)),
            normal = Eigen::Vector2d(std::cos(t) / b, std::sin(t) / a).normalized();
        const Eigen::Vector2d q = on + off * b * normal;
        double best = std::numeric_limits<double>::infinity();
        for (const Eigen::Vector2d& e : ellipse) best = std::min(best, (e - q).norm());
        truth.push_back(off < 0 ? -best : best);
        pts.push_back(pose.to_world(Vec3(0.3, q.x(), q.y())));
      }
    Eigen::VectorXd d;
    tube.surface_distances(pts, d, nullptr);
    // within 0.1 b of the wall (where a fit's points weigh: a few noise levels of at most 3% of
    // the feature), and out to 0.3 b
    double near = 0, far = 0;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      const double e = std::abs(d[static_cast<Eigen::Index>(i)] - truth[i]);
      (std::abs(truth[i]) < 0.11 * b ? near : far) = std::max(std::abs(truth[i]) < 0.11 * b ? near : far, e);
    }
    INFO("aspect " << aspect << ": worst error " << near << " near the wall, " << far << " out to 0.3 b, of b " << b);
    CHECK(near < 0.002 * b);
    CHECK(far < 0.02 * b);
    tube.surface_distances({pose.center}, d, nullptr);
    CHECK(d[0] == Approx(-b).epsilon(1e-9)); // the axis: the minor semi-axis inside
  }
  // radius_v > radius_u turns the section by 90 degrees: the same surface
  TubeTemplate swapped(TubeParams{tilted_pose(Vec3::Zero()), 0.7, 1.1}, 1.0);
  const TubeTemplate before = swapped;
  canonicalize(swapped.params);
  CHECK(swapped.params.radius_u == 1.1);
  CHECK(swapped.params.radius_v == 0.7);
  CHECK(swapped.params.pose.axis().dot(before.params.pose.axis()) == Approx(1));
  std::vector<Vec3> probe{{0.3, 0.9, 0.2}, {-0.2, -0.4, 1.3}, {0.1, 0.05, -0.5}};
  Eigen::VectorXd d0, d1;
  before.surface_distances(probe, d0, nullptr), swapped.surface_distances(probe, d1, nullptr);
  CHECK((d0 - d1).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("tube: the wall is at radius from the axis, T^O is the 0.8 r disk", "[templates][tube]") {
  TubeParams p;
  p.pose = tilted_pose(Vec3(2, -1, 0.5));
  p.radius_u = p.radius_v = 0.35;
  const TubeTemplate tube(p, 1.2);
  const Digitized d = tube.digitize(9);
  const Vec3 o = p.pose.center, u = p.pose.axis();
  for (auto v : d.inner.vertices()) {
    const Vec3 x = to_eigen(d.inner.point(v)) - o;
    CHECK((x - x.dot(u) * u).norm() == Approx(0.35));
    CHECK(std::abs(x.dot(u)) <= 0.6 + 1e-12);
  }
  double outer = 0;
  for (auto v : d.outer.vertices()) {
    const Vec3 x = to_eigen(d.outer.point(v)) - o;
    CHECK(std::abs(x.dot(u)) < 1e-12);
    outer = std::max(outer, x.norm());
  }
  CHECK(outer == Approx(0.8 * 0.35));
  // outward: every wall face normal points away from the axis
  for (auto f : d.inner.faces()) {
    std::vector<Vec3> q;
    for (auto v : vertices_around_face(d.inner.halfedge(f), d.inner)) q.push_back(to_eigen(d.inner.point(v)));
    const Vec3 c = (q[0] + q[1] + q[2]) / 3 - o;
    CHECK((q[1] - q[0]).cross(q[2] - q[0]).dot(c - c.dot(u) * u) > 0);
  }
}

TEST_CASE("analytic parameter derivatives match central finite differences", "[templates][derivatives]") {
  const FourTemplates x = four_templates();
  SECTION("bump") { check_jacobian(x.bump, x.bump.layout(15)); }
  SECTION("ridge") { check_jacobian(x.ridge, x.ridge.layout(15)); }
  SECTION("hole") { check_jacobian(x.hole, x.hole.layout(9)); }
  SECTION("tube") { check_jacobian(x.tube, x.tube.layout(9)); }
  SECTION("near the identity rotation") {
    BumpTemplate flat = x.bump;
    flat.params.pose.rotation = Vec3(1e-9, -2e-9, 0);
    check_jacobian(flat, flat.layout(11));
  }
}

// The batch evaluation the fits use: the same values and derivatives as one sample at a time.
void check_batch(const FeatureTemplate& t, const PartLayout& part) {
  std::vector<Vec3> points;
  Eigen::MatrixXd J;
  t.points(part.samples, points, J);
  REQUIRE(points.size() == part.samples.size());
  REQUIRE(J.rows() == 3 * static_cast<Eigen::Index>(points.size()));
  double worst = 0, worst_j = 0;
  for (std::size_t i = 0; i < part.samples.size(); ++i) {
    Eigen::Matrix3Xd Ji;
    const Vec3 p = t.point(part.samples[i], Ji);
    worst = std::max(worst, (p - points[i]).cwiseAbs().maxCoeff());
    worst_j = std::max(worst_j, (Ji - J.middleRows<3>(3 * static_cast<Eigen::Index>(i))).cwiseAbs().maxCoeff());
  }
  CHECK(worst == 0.0);
  CHECK(worst_j == 0.0);
  std::vector<Vec3> plain;
  t.points(part.samples, plain);
  double worst_plain = 0;
  for (std::size_t i = 0; i < part.samples.size(); ++i)
    worst_plain = std::max(worst_plain, (t.point(part.samples[i]) - plain[i]).cwiseAbs().maxCoeff());
  CHECK(worst_plain == 0.0);
}

TEST_CASE("points(samples) gives point(sample) and point(sample, J) for every sample, bit for bit",
          "[templates][derivatives]") {
  const FourTemplates x = four_templates();
  check_batch(x.bump, x.bump.layout(9).inner);
  check_batch(x.ridge, x.ridge.layout(9).inner);
  check_batch(x.hole, x.hole.layout(9).inner);
  check_batch(x.hole, x.hole.layout(9).outer);
  check_batch(x.tube, x.tube.layout(9).inner);
}

TEST_CASE("digitized templates are valid oriented meshes without self-intersections", "[templates][digitize]") {
  const FourTemplates x = four_templates();
  const Vec3 normal = tilted_pose().normal();
  for (int n : {5, 30}) {
    for (const FeatureTemplate* tmpl : std::vector<const FeatureTemplate*>{&x.bump, &x.ridge, &x.hole, &x.tube}) {
      const Digitized d = tmpl->digitize(n);
      INFO(tmpl->name() << " at " << n << " x " << n);
      const SurfaceCheck inner = check_surface(d.inner);
      CHECK(inner.ok());
      CHECK(d.inner.number_of_vertices() == d.layout.inner.samples.size());
      if (tmpl->type() == TemplateType::bump || tmpl->type() == TemplateType::ridge) {
        CHECK(d.inner.number_of_vertices() == static_cast<std::size_t>(n * n));
        CHECK(d.outer.is_empty());
        CHECK(faces_point_along(d.inner, normal));
        CHECK(inner.boundary_loops == 1);
      } else {
        CHECK(check_surface(d.outer).ok());
        CHECK(check_surface(d.outer).boundary_loops == 1);
      }
      if (tmpl->type() == TemplateType::hole) {
        CHECK(inner.boundary_loops == 2); // the patch boundary and the wall's bottom
        CHECK(faces_point_along(d.outer, normal));
      }
      if (tmpl->type() == TemplateType::tube) CHECK(inner.boundary_loops == 2); // the two ends
    }
  }
}

TEST_CASE("the 5 x 5 density still resolves the feature", "[templates][digitize]") {
  const Pose pose = tilted_pose();
  const Patch patch = patch_around(pose.center, 16); // a small feature on a large patch
  BumpParams b;
  b.pose = pose, b.height = 1.0, b.radius_u = 2.0, b.radius_v = 1.0;
  const BumpTemplate bump(b, patch);
  const Digitized d5 = bump.digitize(5);
  CHECK(max_height(d5.inner, pose) == Approx(1.0)); // the apex is a sample
  int on_feature = 0;
  for (auto v : d5.inner.vertices()) on_feature += pose.to_local(to_eigen(d5.inner.point(v))).z() > 0.1;
  CHECK(on_feature >= 1);
  // A uniform 5 x 5 grid with spacing 4 would miss a bump 2 x 4 wide entirely unless it sat on a
  // sample; the graded grid puts a 3 x 3 block of samples across the footprint's box.
  const Layout l = bump.layout(5);
  const PatchFrame f = patch_frame(patch, pose);
  const Vec3 c = pose.center - f.c;
  int inside_box = 0;
  const double ex = std::sqrt(4 * std::pow(pose.axis().dot(f.e1), 2) + std::pow(pose.axis().dot(f.e2), 2));
  for (const Sample& s : l.inner.samples)
    inside_box += std::abs(s.s - c.dot(f.e1)) <= ex + 1e-9 && std::abs(s.t - c.dot(f.e2)) <= 2.1;
  CHECK(inside_box >= 9);

  for (double angle : {0.0, 0.3, 0.8, 1.3}) {
    RidgeParams r;
    r.pose = Pose::from_axes(pose.center, pose.normal(), Vec3(std::cos(angle), std::sin(angle), 0));
    r.height = 1.0, r.half_width = 1.0;
    const RidgeTemplate ridge(r, patch);
    INFO("ridge at angle " << angle);
    CHECK(max_height(ridge.digitize(5).inner, r.pose) >= 0.3);
  }
}

TEST_CASE("parameter vectors pack and unpack with the names of docs/templates.md", "[templates]") {
  BumpTemplate bump;
  bump.params.height = 2, bump.params.radius_u = 3, bump.params.radius_v = 1;
  const std::vector<std::string> names = bump.parameter_names();
  REQUIRE(names.size() == 9);
  CHECK(names[6] == "height");
  CHECK(names[7] == "radius_u");
  CHECK(names[8] == "radius_v");
  CHECK(RidgeTemplate().parameter_names().back() == "half_width");
  CHECK(HoleTemplate().parameter_names().back() == "chamfer");
  CHECK(TubeTemplate().parameter_names().back() == "radius_v");
  CHECK(bump.base_patch() == &bump.patch);
  CHECK(TubeTemplate().base_patch() == nullptr);
  Eigen::VectorXd q = bump.parameters();
  q[7] = 4;
  bump.set_parameters(q);
  CHECK(bump.params.radius_u == 4);
  CHECK_THROWS(bump.set_parameters(Eigen::VectorXd::Zero(3)));
  CHECK(template_type_from_string("hole") == TemplateType::hole);
  CHECK_THROWS(template_type_from_string("blob"));
  CHECK_THROWS(bump.layout(1));
}

TEST_CASE("canonical bumps have radius_u >= radius_v and keep their surface", "[templates]") {
  BumpParams p;
  p.pose = tilted_pose();
  p.height = 1, p.radius_u = 0.5, p.radius_v = 1.5;
  BumpParams c = p;
  canonicalize(c);
  CHECK(c.radius_u == 1.5);
  CHECK(c.radius_v == 0.5);
  CHECK((c.pose.normal() - p.pose.normal()).norm() < 1e-12);
  CHECK(std::abs(c.pose.axis().dot(p.pose.axis())) < 1e-12); // turned by 90 degrees
  // the same surface: compare points of the two at the same patch samples
  const Patch patch = patch_around(p.pose.center, 6);
  const BumpTemplate a(p, patch), b(c, patch);
  for (const Sample& s : a.layout(12).inner.samples) CHECK((a.point(s) - b.point(s)).norm() < 1e-12);
}

TEST_CASE("surface distances' parameter Jacobians match central differences for every type", "[templates][gradient]") {
  const Pose pose = Pose::from_axes(Vec3(0.2, 0.1, -0.3), Vec3(0.2, -0.1, 1).normalized(), Vec3(1, 0.5, 0));
  Patch patch;
  patch.center = pose.center, patch.length_x = patch.length_y = 12;
  BumpParams b;
  b.pose = pose, b.height = 1.2, b.radius_u = 2.5, b.radius_v = 1.5;
  RidgeParams r;
  r.pose = pose, r.height = -0.8, r.half_width = 1.7;
  HoleParams h;
  h.pose = pose, h.radius_u = 2.5, h.radius_v = 1.6, h.depth = 0.7, h.chamfer = 0.2;
  TubeParams t;
  t.pose = pose, t.radius_u = 1.3, t.radius_v = 1.3;
  std::vector<std::unique_ptr<FeatureTemplate>> all;
  all.push_back(std::make_unique<BumpTemplate>(b, patch));
  all.push_back(std::make_unique<RidgeTemplate>(r, patch));
  all.push_back(std::make_unique<HoleTemplate>(h, patch));
  all.push_back(std::make_unique<TubeTemplate>(t, 2.0));
  all.push_back(std::make_unique<TubeTemplate>(TubeParams{pose, 1.6, 0.9}, 2.0)); // an elliptic section
  all.push_back(std::make_unique<StepTemplate>(StepParams{pose, 0.9, 1.4}, patch));
  // points on and off each surface: over the feature, on its flank, over the plate (where the
  // distances and their Jacobians are a closed form: beyond the bump's ellipse, the ridge's and the
  // step's band on either side, over the hole's plate, near its rim too), inside the hole's rim and
  // below it, around the tube
  std::vector<Vec3> local = {{0.3, 0.2, 1.4},  {1.1, -0.6, 0.5},  {-1.8, 0.9, -0.3},  {4.0, 3.0, 0.2},
                             {0.5, 1.2, -0.4}, {2.0, -1.0, -1.1}, {0.2, 0.4, 1.9},    {2.35, 0.05, -0.1},
                             {1.0, -2.5, 0.4}, {-2.0, 2.2, 1.3},  {-3.0, -4.0, -0.6}, {2.9, 0.3, 0.25}};
  std::vector<Vec3> points;
  for (const Vec3& l : local) points.push_back(pose.to_world(l));
  for (const auto& tmpl : all) {
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    tmpl->surface_distances(points, d, &J);
    Eigen::VectorXd plain;
    tmpl->surface_distances(points, plain, nullptr);
    CHECK((plain - d).cwiseAbs().maxCoeff() < 1e-12);
    const Eigen::VectorXd q = tmpl->parameters();
    for (Eigen::Index k = 0; k < q.size(); ++k) {
      auto plus = tmpl->clone(), minus = tmpl->clone();
      Eigen::VectorXd qp = q, qm = q;
      const double step = 1e-6;
      qp[k] += step, qm[k] -= step;
      plus->set_parameters(qp), minus->set_parameters(qm);
      Eigen::VectorXd dp, dm;
      plus->surface_distances(points, dp, nullptr);
      minus->surface_distances(points, dm, nullptr);
      const Eigen::VectorXd fd = (dp - dm) / (2 * step);
      INFO(tmpl->name() << " parameter " << k << ": analytic " << J.col(k).transpose() << " differences "
                        << fd.transpose());
      CHECK((fd - J.col(k)).cwiseAbs().maxCoeff() <= 1e-5 * std::max(1.0, J.col(k).cwiseAbs().maxCoeff()));
    }
  }
}

namespace {
// Distance from p to the polyline through `c` (closed: the last point joins the first).
double polyline_distance(const std::vector<Vec3>& c, bool closed, const Vec3& p) {
  double best = std::numeric_limits<double>::infinity();
  const std::size_t segments = closed ? c.size() : c.size() - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const Vec3 a = c[i], b = c[(i + 1) % c.size()];
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    best = std::min(best, (a + t * (b - a) - p).norm());
  }
  return best;
}
} // namespace

TEST_CASE("swept tubes: radius, rotation-minimizing frames, closed rings and crossings", "[templates][tube]") {
  SECTION("an open helix tube") {
    const std::vector<Vec3> c = helix_centerline(5, 6, 2, 240);
    const Mesh tube = sweep_circle(c, std::vector<double>(c.size(), 1.0), false, 32);
    const SurfaceCheck check = check_surface(tube);
    CHECK(check.ok());
    CHECK(check.boundary_loops == 2);
    ScanOptions o;
    o.points = 3000, o.seed = 5;
    double worst = 0;
    for (const Point& p : sample_surface(tube, o).points)
      worst = std::max(worst, std::abs(polyline_distance(c, false, to_eigen(p)) - 1.0));
    CHECK(worst < 0.01); // chords of 32 vertices around and of the polyline
  }
  SECTION("a closed figure eight: no twist at the seam; crossing itself when its lobes pass closer than 2r") {
    const std::vector<Vec3> c = figure_eight_centerline(10, 3, 400);
    const Mesh apart = sweep_circle(c, std::vector<double>(c.size(), 1.0), true, 24);
    const SurfaceCheck a = check_surface(apart);
    CHECK(a.ok());
    CHECK(a.closed());
    CHECK(a.outward_oriented);
    // the edges across the seam (last ring to first) are as long as those one ring earlier:
    // frames that met twisted at the seam would skew them (by r times the twist)
    const Geometry g = to_geometry(apart);
    const std::size_t n = c.size();
    auto longest_between = [&](std::size_t i, std::size_t j) {
      double longest = 0;
      for (std::size_t k = 0; k < 24; ++k)
        longest = std::max(longest, (to_eigen(g.points[j * 24 + k]) - to_eigen(g.points[i * 24 + k])).norm());
      return longest;
    };
    CHECK(longest_between(n - 1, 0) < 1.1 * longest_between(n - 2, n - 1));
    const Mesh crossing = sweep_circle(figure_eight_centerline(10, 0.5, 400), std::vector<double>(400, 1.0), true, 24);
    CHECK(check_surface(crossing).self_intersections > 0);
  }
  SECTION("bad input") {
    CHECK_THROWS_AS(sweep_circle({Vec3::Zero()}, {1.0}, false), InvalidArgument);
    CHECK_THROWS_AS(sweep_circle({Vec3::Zero(), Vec3::UnitX()}, {1.0}, false), InvalidArgument);
    CHECK_THROWS_AS(sweep_circle({Vec3::Zero(), Vec3::UnitX()}, {1.0, 0.0}, false), InvalidArgument);
    CHECK_THROWS_AS(sweep_circle({Vec3::Zero(), Vec3::Zero(), Vec3::UnitX()}, {1.0, 1.0, 1.0}, false), InvalidArgument);
  }
}

TEST_CASE("typed parameters: each type's own struct, no other type's", "[templates]") {
  const FourTemplates x = four_templates();
  const StepTemplate step(StepParams{tilted_pose(), -0.3, 0.2}, patch_around(tilted_pose().center, 6));
  const FeatureParameters b = typed_parameters(x.bump), s = typed_parameters(step), t = typed_parameters(x.tube);
  REQUIRE(ffit::get_if<BumpParams>(&b) != nullptr);
  CHECK(ffit::get_if<BumpParams>(&b)->radius_u == x.bump.params.radius_u);
  CHECK(ffit::get<StepParams>(s).height == -0.3);
  CHECK(ffit::get<TubeParams>(t).radius() == x.tube.params.radius());
  CHECK(b.name() == "bump");
  // another type's struct is none, and `get` names the type held
  CHECK(ffit::get_if<RidgeParams>(&b) == nullptr);
  CHECK(ffit::get_if<BumpParams>(&s) == nullptr);
  CHECK(ffit::get_if<BumpParams>(static_cast<const FeatureParameters*>(nullptr)) == nullptr);
  CHECK_THROWS_WITH(ffit::get<HoleParams>(s), Catch::Contains("a step's"));
  CHECK_FALSE(FeatureParameters().has_value());
}
