// Curved bases (TEMPLATES-ADDED.md, "Bases"): the surfaces, their exact derivatives, and the
// forms a template keeps through its canonical form and a similarity.
#include <catch2/catch.hpp>

#include <cmath>
#include <memory>
#include <vector>

#include "ffit/kernel/error.h"
#include "ffit/templates/kind.h"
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
  all.push_back(std::make_unique<HoleTemplate>(HoleParams{pose, 2.5, 1.6, 0.7}, patch));
  all.push_back(std::make_unique<StepTemplate>(StepParams{pose, 0.9, 1.3}, patch));
  for (auto& t : all) t->base = base;
  return all;
}

std::vector<Base> curved_bases() {
  return {{BaseType::cylinder, -0.07, 0, 0.4}, {BaseType::sphere, 0.06, 0.06, 0}, {BaseType::quadric, -0.05, 0.03, -0.7}};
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
    for (const Sample& s : sphere.layout(12).inner.samples) worst = std::max(worst, std::abs((sphere.point(s) - center).norm() - R));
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
        worst_batch = std::max(worst_batch, (p - batch[i]).norm() + (J - JB.middleRows<3>(3 * static_cast<Eigen::Index>(i))).norm());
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
      for (const Vec3& l : {Vec3(0.3, 0.2, 1.4), Vec3(1.1, -0.6, 0.5), Vec3(-1.8, 0.9, -0.3), Vec3(4.0, 3.0, 0.2), Vec3(0.5, 1.2, -0.4),
                            Vec3(2.0, -1.0, -1.1), Vec3(-3.5, -2.5, 0.6)})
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
      if (auto* b = dynamic_cast<BumpTemplate*>(c.get())) b->params.height = -1.2, std::swap(b->params.radius_u, b->params.radius_v);
      auto original = c->clone();
      const Pose before = c->pose();
      c->kind().canonicalize(*c, false);
      carry_base(*c, before);
      std::vector<Vec3> points;
      for (int i = 0; i < 30; ++i) points.push_back(before.to_world(Vec3(-4 + 0.27 * i, 2.5 - 0.19 * i, 0.3 * std::cos(i))));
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
