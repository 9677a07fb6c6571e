// The contract every registered template kind keeps (ffit/templates/kind.h, templates.h), checked
// over `template_kinds()`: a kind registered later gets these cases without a line of test code.
// No type is named here. Each kind's sample templates are made through the kind from its
// parameters' roles: a tilted pose off the patch's center, and on a plane and, where the kind
// has a patch, on a quadric base.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <typeinfo>
#include <vector>

#include "ffit/extend/report.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/mesh_check.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/templates.h"
#include "support.h"

using namespace ffit;
using ffit::test::eigen_points;
using ffit::test::largest_move;

namespace {

// The sample templates' pose: tilted from every axis, its in-plane axis off the patch's.
Pose sample_pose() { return Pose::from_axes(Vec3(0.3, -0.2, 1.0), Vec3(0.15, -0.1, 1).normalized(), Vec3(1, 0.6, 0)); }

// A patch of 6 x 4.8 whose center is off the feature's.
Patch sample_patch(const Pose& pose) {
  Patch p;
  p.center = pose.center + Vec3(0.4, 0.1, 0);
  p.reference = Vec3(1, 0, 0);
  p.length_x = 6;
  p.length_y = 4.8;
  return p;
}

// The intrinsics from their roles and the patch's smaller side S: the k-th extent 0.17 S 0.75^k
// (a radius, then a smaller one: a canonical a >= b, and inside the patch), the k-th height
// 0.1 S 0.75^k, the k-th depth 0.12 S 0.4^k (a second depth well inside the first, ending
// between two rows of the wall's layout at the densities below: at a row the points bend).
Eigen::VectorXd sample_intrinsics(const TemplateKind& kind, double S) {
  const std::vector<ParameterSpec>& specs = kind.intrinsics();
  Eigen::VectorXd q(static_cast<Eigen::Index>(specs.size()));
  std::map<ParameterRole, int> seen;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const int k = seen[specs[i].role]++;
    double& x = q[static_cast<Eigen::Index>(i)];
    switch (specs[i].role) {
      case ParameterRole::extent:
        x = 0.17 * S * std::pow(0.75, k);
        break;
      case ParameterRole::height:
        x = 0.1 * S * std::pow(0.75, k);
        break;
      case ParameterRole::depth:
        x = 0.12 * S * std::pow(0.4, k);
        break;
    }
  }
  return q;
}

// A quadric base that bends within what a patch allows (curvatures below 1 / S).
Base sample_base(double S) {
  Base b;
  b.type = BaseType::quadric;
  b.k1 = 0.25 / S, b.k2 = -0.15 / S, b.angle = 0.4;
  return b;
}

struct Specimen {
  std::string label;                  // the kind's name, and "on a quadric" for the curved base
  std::unique_ptr<FeatureTemplate> t; // the template
  double S = 1;                       // its patch's smaller side: the lengths' scale
};

// A kind's sample templates: on a plane, and where it has a patch (a base to sit on) on a quadric.
std::vector<Specimen> specimens(const TemplateKind& kind) {
  const Pose pose = sample_pose();
  const Patch patch = sample_patch(pose);
  const double S = patch_size(patch);
  std::vector<Specimen> out;
  out.push_back({kind.name(), kind.make(pose, sample_intrinsics(kind, S), patch), S});
  if (out.back().t->base_patch()) {
    std::unique_ptr<FeatureTemplate> curved = kind.make(pose, sample_intrinsics(kind, S), patch);
    curved->base = sample_base(S);
    curved->set_parameters(curved->parameters());
    out.push_back({kind.name() + " on a quadric", std::move(curved), S});
  }
  return out;
}

std::vector<const PartLayout*> parts(const Layout& layout) { return {&layout.inner, &layout.outer}; }

// Whether a template is a height field over its base: it has a patch, and no T^O (templates.h:
// T^O is empty for a height field, and otherwise a void or a disk across an axis).
bool height_field(const FeatureTemplate& t) { return t.base_patch() && t.layout(5).outer.samples.empty(); }

// The largest |distance| from `points` to a template's surface.
double farthest(const FeatureTemplate& t, const std::vector<Vec3>& points) {
  Eigen::VectorXd d;
  t.surface_distances(points, d, nullptr);
  return d.size() ? d.cwiseAbs().maxCoeff() : 0.0;
}

std::vector<Vec3> inner_points(const FeatureTemplate& t, int n) {
  std::vector<Vec3> p;
  t.points(t.layout(n).inner.samples, p);
  return p;
}

// Whether calling `f` throws an InvalidArgument itself, not one derived from it (an InvalidEdit
// is an edit refused, not a type without the operation).
template <class F>
bool throws_exactly_invalid_argument(F&& f) {
  try {
    f();
  } catch (const InvalidArgument& e) {
    return typeid(e) == typeid(InvalidArgument);
  } catch (...) {
    return false;
  }
  return false;
}

} // namespace

TEST_CASE("every kind: the registry finds it, its template's names and parameter vector round trip", "[kinds]") {
  const auto& kinds = template_kinds();
  REQUIRE(!kinds.empty());
  for (std::size_t index = 0; index < kinds.size(); ++index) {
    const TemplateKind& kind = *kinds[index];
    DYNAMIC_SECTION(kind.name()) {
      CHECK(static_cast<std::size_t>(kind.type()) == index); // in the order of TemplateType
      CHECK(&template_kind(kind.type()) == &kind);
      CHECK(&template_kind(kind.name()) == &kind);
      CHECK(to_string(kind.type()) == kind.name());
      CHECK(template_type_from_string(kind.name()) == kind.type());
      const std::vector<TemplateType> in_region = region_types();
      CHECK(std::count(in_region.begin(), in_region.end(), kind.type()) == (kind.fitted_in_region() ? 1 : 0));
      for (const Specimen& sp : specimens(kind)) {
        const FeatureTemplate& t = *sp.t;
        INFO(sp.label);
        CHECK(t.type() == kind.type());
        CHECK(&t.kind() == &kind);
        CHECK(t.name() == kind.name());
        const std::vector<std::string> names = t.parameter_names();
        const Eigen::VectorXd q = t.parameters();
        const std::size_t m = kind.intrinsics().size();
        const std::size_t base_entries = t.base.type == BaseType::plane ? 0 : 3;
        REQUIRE(names.size() == static_cast<std::size_t>(q.size()));
        REQUIRE(names.size() == 6 + m + base_entries);
        for (std::size_t i = 0; i < m; ++i) CHECK(names[6 + i] == kind.intrinsics()[i].name);
        if (base_entries) {
          CHECK(names[6 + m] == "base_k1");
          CHECK(names[7 + m] == "base_k2");
          CHECK(names[8 + m] == "base_angle");
          CHECK(q[static_cast<Eigen::Index>(6 + m)] == t.base.k1);
          CHECK(q[static_cast<Eigen::Index>(7 + m)] == t.base.k2);
          CHECK(q[static_cast<Eigen::Index>(8 + m)] == t.base.angle);
        }
        // make() keeps the pose and the intrinsics as given, in the kind's order
        const Pose pose = sample_pose();
        CHECK((q.head<3>() == pose.center));
        CHECK((q.segment<3>(3) == pose.rotation));
        CHECK((t.pose().center == pose.center));
        CHECK((t.pose().rotation == pose.rotation));
        CHECK((q.segment(6, static_cast<Eigen::Index>(m)) == sample_intrinsics(kind, sp.S)));
        // set_parameters(parameters()) and clone() leave every point bit for bit
        const std::unique_ptr<FeatureTemplate> again = t.clone(), copy = t.clone();
        again->set_parameters(q);
        CHECK((again->parameters() == q));
        const Layout layout = t.layout(8);
        std::size_t differ = 0, samples = 0;
        for (const PartLayout* part : parts(layout))
          for (const Sample& s : part->samples) {
            const Vec3 p = t.point(s);
            differ += !(again->point(s) == p) + !(copy->point(s) == p);
            ++samples;
          }
        CHECK(samples > 0);
        CHECK(differ == 0);
        // and a changed vector is taken: an intrinsic moved by 10% moves the surface
        Eigen::VectorXd q2 = q;
        q2[6] *= 1.1;
        again->set_parameters(q2);
        CHECK(again->parameters()[6] == q2[6]);
        CHECK(largest_move(inner_points(*again, 8), inner_points(t, 8)) > 0);
      }
    }
  }
}

TEST_CASE("every kind: point(sample, J) matches central differences, and points() matches point() bit for bit",
          "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      for (const Specimen& sp : specimens(*kind)) {
        const FeatureTemplate& t = *sp.t;
        const Eigen::VectorXd q0 = t.parameters();
        const Layout layout = t.layout(8);
        const test::PointJacobianCheck c = test::check_point_jacobian(t, parts(layout));
        REQUIRE(c.columns_ok);
        CHECK(c.value_gap <= 1e-12 * sp.S);
        INFO(sp.label << ": worst relative difference " << c.worst << ", " << c.where);
        CHECK(c.worst < 1e-5);
        // the batch: the same values and derivatives as one sample at a time
        for (const PartLayout* part : parts(layout)) {
          std::vector<Vec3> points, plain;
          Eigen::MatrixXd J;
          t.points(part->samples, points, J);
          t.points(part->samples, plain);
          REQUIRE(points.size() == part->samples.size());
          REQUIRE(plain.size() == part->samples.size());
          REQUIRE(J.rows() == 3 * static_cast<Eigen::Index>(points.size()));
          REQUIRE(J.cols() == q0.size());
          std::size_t differ = 0;
          for (std::size_t i = 0; i < part->samples.size(); ++i) {
            Eigen::Matrix3Xd Ji;
            const Vec3 p = t.point(part->samples[i], Ji);
            differ += !(p == points[i]) + !(t.point(part->samples[i]) == plain[i]) +
                      !(Ji == J.middleRows<3>(3 * static_cast<Eigen::Index>(i)));
          }
          CHECK(differ == 0);
        }
      }
    }
  }
}

TEST_CASE("every kind: surface_distances' Jacobian matches central differences", "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      for (const Specimen& sp : specimens(*kind)) {
        const FeatureTemplate& t = *sp.t;
        const double S = sp.S;
        // points off the surface: T^I's samples moved a few percent of S along a fixed direction
        // slanted to every part, and points spread over the box about the feature (fixed seed)
        const Pose pose = t.pose();
        const Vec3 slant = pose.matrix() * Vec3(0.3, -0.5, 0.8).normalized();
        std::vector<Vec3> points;
        int k = 0;
        for (const Vec3& p : inner_points(t, 8)) points.push_back(p + 0.03 * S * (k++ % 3 - 1.0 + 0.3) * slant);
        std::mt19937 rng(20270101);
        std::uniform_real_distribution<double> u(-0.5, 0.5);
        for (int i = 0; i < 60; ++i) points.push_back(pose.to_world(Vec3(S * u(rng), S * u(rng), 0.6 * S * u(rng))));
        Eigen::VectorXd d, plain;
        Eigen::MatrixXd J;
        t.surface_distances(points, d, &J);
        t.surface_distances(points, plain, nullptr);
        REQUIRE(d.size() == static_cast<Eigen::Index>(points.size()));
        REQUIRE(J.rows() == d.size());
        const Eigen::VectorXd q = t.parameters();
        REQUIRE(J.cols() == q.size());
        CHECK((plain - d).cwiseAbs().maxCoeff() <= 1e-12 * S);
        double worst = 0;
        std::string worst_name;
        for (Eigen::Index c = 0; c < q.size(); ++c) {
          auto plus = t.clone(), minus = t.clone();
          Eigen::VectorXd qp = q, qm = q;
          const double h = 1e-6 * std::max(1.0, std::abs(q[c]));
          qp[c] += h, qm[c] -= h;
          plus->set_parameters(qp), minus->set_parameters(qm);
          Eigen::VectorXd dp, dm;
          plus->surface_distances(points, dp, nullptr);
          minus->surface_distances(points, dm, nullptr);
          const double e =
              ((dp - dm) / (2 * h) - J.col(c)).cwiseAbs().maxCoeff() / std::max(1.0, J.col(c).cwiseAbs().maxCoeff());
          if (e > worst) worst = e, worst_name = t.parameter_names()[static_cast<std::size_t>(c)];
        }
        INFO(sp.label << ": worst relative difference " << worst << " (" << worst_name << ")");
        CHECK(worst < 1e-5);
        // T^I's own points are on the surface its distances measure, on every base
        const double off = farthest(t, inner_points(t, 8));
        INFO(sp.label << ": T^I's points up to " << off << " off its surface");
        CHECK(off <= 1e-9 * S);
      }
    }
  }
}

TEST_CASE(
    "every kind: digitized meshes are valid, their vertices the samples' points, a height field's T^I facing "
    "its normal's side",
    "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      for (const Specimen& sp : specimens(*kind)) {
        const FeatureTemplate& t = *sp.t;
        const Vec3 normal = t.pose().normal();
        for (int n : {5, 20}) {
          const Digitized d = t.digitize(n);
          INFO(sp.label << " at density " << n);
          CHECK(d.inner.number_of_vertices() > 0);
          CHECK(d.inner.number_of_faces() > 0);
          const std::vector<std::pair<const Mesh*, const PartLayout*>> meshes{{&d.inner, &d.layout.inner},
                                                                              {&d.outer, &d.layout.outer}};
          for (const auto& [mesh, part] : meshes) {
            // every face of the layout made it into the mesh, on vertices that exist
            CHECK(mesh->number_of_vertices() == part->samples.size());
            CHECK(mesh->number_of_faces() == part->faces.size());
            std::size_t bad_index = 0, moved = 0;
            for (const Face& f : part->faces)
              for (std::uint32_t v : f) bad_index += v >= part->samples.size();
            CHECK(bad_index == 0);
            for (std::size_t i = 0; i < part->samples.size() && i < mesh->number_of_vertices(); ++i)
              moved += !(to_eigen(mesh->point(Mesh::Vertex_index(static_cast<Mesh::size_type>(i)))) ==
                         t.point(part->samples[i]));
            CHECK(moved == 0);
            if (mesh->is_empty()) continue;
            CHECK(mesh->is_valid(false));
            const SurfaceCheck check = check_surface(*mesh);
            CHECK(check.valid);
            CHECK(check.degenerate_faces == 0);
            CHECK(check.self_intersections == 0);
          }
          // a height field's T^I, and T^O on a patch (a void in the base), face the normal's side
          if (t.base_patch()) {
            std::size_t against = 0, faces = 0;
            for (const Mesh* mesh : {height_field(t) ? &d.inner : nullptr, &d.outer}) {
              if (!mesh) continue;
              for (auto f : mesh->faces()) {
                std::vector<Vec3> p;
                for (auto v : vertices_around_face(mesh->halfedge(f), *mesh)) p.push_back(to_eigen(mesh->point(v)));
                against += !((p[1] - p[0]).cross(p[2] - p[0]).dot(normal) > 0);
                ++faces;
              }
            }
            CHECK(faces > 0);
            CHECK(against == 0);
          }
        }
      }
    }
  }
}

TEST_CASE("every kind: the canonical form is idempotent and keeps the surface; a section has its count of samples",
          "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      for (const Specimen& sp : specimens(*kind)) {
        const double S = sp.S;
        // the sample and variants that a canonical form may change: turned about its normal by a
        // half and a quarter turn, its normal flipped (a half turn about its axis), its heights negated
        std::vector<std::pair<std::string, std::unique_ptr<FeatureTemplate>>> variants;
        variants.emplace_back("as made", sp.t->clone());
        const Mat3 R = sp.t->pose().matrix();
        const auto turned = [&](const Mat3& by) {
          auto v = sp.t->clone();
          Eigen::VectorXd q = v->parameters();
          q.segment<3>(3) = rotation_vector(R * by);
          v->set_parameters(q);
          return v;
        };
        Mat3 half, quarter, flip;
        half << -1, 0, 0, 0, -1, 0, 0, 0, 1;
        quarter << 0, -1, 0, 1, 0, 0, 0, 0, 1;
        flip << 1, 0, 0, 0, -1, 0, 0, 0, -1;
        variants.emplace_back("turned 180 degrees about its normal", turned(half));
        variants.emplace_back("turned 90 degrees about its normal", turned(quarter));
        variants.emplace_back("its normal flipped", turned(flip));
        {
          auto v = sp.t->clone();
          Eigen::VectorXd q = v->parameters();
          for (std::size_t i = 0; i < kind->intrinsics().size(); ++i)
            if (kind->intrinsics()[i].role == ParameterRole::height) q[static_cast<Eigen::Index>(6 + i)] *= -1;
          v->set_parameters(q);
          variants.emplace_back("its heights negated", std::move(v));
        }
        for (const auto& [what, v] : variants)
          for (bool oriented : {false, true}) {
            INFO(sp.label << ", " << what << (oriented ? ", oriented" : ", bare"));
            // (the fitter's canonical form: the kind's, its base carried into the new frame)
            const auto canonical = [&](FeatureTemplate& x) {
              const Pose before = x.pose();
              kind->canonicalize(x, oriented);
              carry_base(x, before);
            };
            auto once = v->clone();
            canonical(*once);
            auto twice = once->clone();
            canonical(*twice);
            REQUIRE(twice->parameters().size() == once->parameters().size());
            CHECK((twice->parameters() - once->parameters()).cwiseAbs().maxCoeff() <= 1e-12 * S);
            CHECK(twice->base.type == once->base.type);
            // the same surface: the same distances (unsigned: a flipped normal turns their sign)
            // from each one's points and from points about them
            std::vector<Vec3> probe = inner_points(*v, 12), other = inner_points(*once, 12);
            probe.insert(probe.end(), other.begin(), other.end());
            // (spread at random, fixed seed: a point on an axis of symmetry has no direction)
            const Pose pose = v->pose();
            std::mt19937 rng(20270102);
            std::uniform_real_distribution<double> u(-0.5, 0.5);
            for (int i = 0; i < 40; ++i) probe.push_back(pose.to_world(Vec3(S * u(rng), S * u(rng), 0.6 * S * u(rng))));
            Eigen::VectorXd d0, d1;
            v->surface_distances(probe, d0, nullptr);
            once->surface_distances(probe, d1, nullptr);
            CHECK((d0.cwiseAbs() - d1.cwiseAbs()).cwiseAbs().maxCoeff() <= 1e-9 * S);
          }
        // a section: `count` samples, each a point of the instance; a kind that slides along its
        // axis runs across its patch and has one (kind.h); one without says so with InvalidArgument
        for (int count : {3, 9, 16}) {
          INFO(sp.label << ": a section of " << count);
          bool has = true;
          Section section;
          try {
            section = kind->section(*sp.t, count, 1.5);
          } catch (const InvalidArgument& e) {
            has = false;
            CHECK(typeid(e) == typeid(InvalidArgument));
          }
          if (!kind->slides().empty()) CHECK(has);
          if (!has) continue;
          CHECK(section.samples.size() == static_cast<std::size_t>(count));
          std::size_t finite = 0;
          for (const Sample& s : section.samples) finite += sp.t->point(s).allFinite();
          CHECK(finite == section.samples.size());
        }
      }
    }
  }
}

TEST_CASE(
    "every kind: deform by factors of 1 moves nothing, by 1.2 the feature moves and the rest stays; a kind "
    "without a patch refuses",
    "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      for (const Specimen& sp : specimens(*kind)) {
        const FeatureTemplate& t = *sp.t;
        INFO(sp.label);
        ScanOptions o;
        o.points = 2000, o.seed = 7;
        std::vector<Vec3> points = eigen_points(sample_template(t, o));
        // the same points moved two patches' lengths along the base: outside the patch
        const std::size_t inside = points.size();
        for (std::size_t i = 0; i < inside; ++i) points.push_back(points[i] + 12 * t.pose().axis());
        std::map<std::string, double> ones;
        for (const ParameterSpec& s : kind->intrinsics()) ones[s.name] = 1;
        std::map<std::string, double> larger = ones;
        larger[kind->intrinsics().front().name] = 1.2;
        if (!t.base_patch()) {
          CHECK(throws_exactly_invalid_argument([&] { kind->deform(points, t, ones, 0.15); }));
          CHECK(throws_exactly_invalid_argument([&] { kind->deform(points, t, larger, 0.15); }));
          continue;
        }
        const std::vector<Vec3> same = kind->deform(points, t, ones, 0.15);
        REQUIRE(same.size() == points.size());
        CHECK(largest_move(points, same) <= 1e-12);
        const std::vector<Vec3> moved = kind->deform(points, t, larger, 0.15);
        REQUIRE(moved.size() == points.size());
        const std::vector<Vec3> in(points.begin(), points.begin() + static_cast<std::ptrdiff_t>(inside)),
            in_moved(moved.begin(), moved.begin() + static_cast<std::ptrdiff_t>(inside));
        const std::vector<Vec3> out(points.begin() + static_cast<std::ptrdiff_t>(inside), points.end()),
            out_moved(moved.begin() + static_cast<std::ptrdiff_t>(inside), moved.end());
        CHECK(largest_move(in, in_moved) > 0.01 * std::abs(t.parameters()[6]));
        CHECK(largest_move(out, out_moved) == 0);
      }
    }
  }
}

TEST_CASE("every kind fitted in a region: its start and fit recover a sampled template, whose report reads back",
          "[kinds]") {
  for (const TemplateKind* kind : template_kinds()) {
    DYNAMIC_SECTION(kind->name()) {
      const std::vector<Specimen> samples = specimens(*kind);
      const FeatureTemplate& truth = *samples.front().t;
      const double S = samples.front().S;
      // a scan of it: 3,000 points with noise 0.2% of the patch, a bare point set
      ScanOptions o;
      o.points = 3000, o.noise = 0.002 * S, o.seed = 11, o.with_normals = false;
      const Region region = prepare_region(sample_template(truth, o), kind->name() + "'s scan");
      if (!kind->fitted_in_region()) {
        CHECK(throws_exactly_invalid_argument([&] { kind->start(region); }));
        CHECK(throws_exactly_invalid_argument([&] { start_template(region, kind->type()); }));
        // its reports are tracks: a report of one alone is refused
        FitResult r;
        r.type = kind->type(), r.fitted = truth.clone(), r.start = truth.clone();
        CHECK_THROWS_AS(parse_report(fit_report(r), "a report"), InvalidInput);
        continue;
      }
      // the start: of the kind, every number finite
      const std::unique_ptr<FeatureTemplate> start = start_template(region, kind->type());
      REQUIRE(start);
      CHECK(start->type() == kind->type());
      CHECK(start->parameters().size() == truth.parameters().size());
      CHECK(start->parameters().allFinite());
      // the fit, on the plane the scan is on
      FitOptions options;
      options.base = BaseType::plane;
      const FitResult fit = fit_template(region, kind->type(), options);
      REQUIRE(fit.fitted);
      CHECK(fit.type == kind->type());
      CHECK(fit.fitted->type() == kind->type());
      CHECK(fit.found);
      // against the truth in the canonical form the fit reports
      const std::unique_ptr<FeatureTemplate> expected = truth.clone();
      kind->canonicalize(*expected, !region.normals.empty());
      const Eigen::VectorXd want = expected->parameters(), got = fit.fitted->parameters();
      REQUIRE(got.size() == want.size());
      const std::vector<std::string> names = truth.parameter_names();
      double worst = 0;
      std::string worst_name;
      for (Eigen::Index i = 6; i < want.size(); ++i) {
        const double e = std::abs(got[i] - want[i]) / S;
        if (e > worst) worst = e, worst_name = names[static_cast<std::size_t>(i)];
      }
      const double tilt = std::acos(std::clamp(fit.fitted->pose().normal().dot(expected->pose().normal()), -1.0, 1.0));
      std::printf(
          "kinds: %-5s fitted from %zu points: worst intrinsic %s off by %.2f%% of the patch, normal %.2f "
          "degrees\n",
          kind->name().c_str(), region.points.size(), worst_name.c_str(), 100 * worst, tilt * 180 / M_PI);
      INFO(kind->name() << ": fitted " << got.transpose() << ", truth " << want.transpose() << "; worst intrinsic "
                        << worst_name << " off by " << 100 * worst << "% of the patch, normal " << tilt * 180 / M_PI
                        << " degrees off" << (fit.found ? "" : "; not found: " + fit.failure));
      CHECK(worst < 0.02);
      CHECK(tilt < 2 * M_PI / 180);
      // the report: the same template back, its numbers the same doubles (its pose, written as a
      // center, normal and axis, a rotation vector again to rounding)
      const FittedFeature back = parse_report(fit_report(fit), "the fit's report");
      REQUIRE(back.single);
      CHECK_FALSE(back.is_track);
      CHECK(back.found == fit.found);
      CHECK(back.single->type() == kind->type());
      CHECK(back.single->base.type == fit.fitted->base.type);
      const Eigen::VectorXd read = back.single->parameters();
      REQUIRE(read.size() == got.size());
      CHECK((read.tail(read.size() - 6) == got.tail(got.size() - 6)));
      CHECK((read - got).cwiseAbs().maxCoeff() <= 1e-12 * S);
      REQUIRE(back.single->base_patch());
      const Patch &pr = *back.single->base_patch(), &pf = *fit.fitted->base_patch();
      CHECK((pr.center == pf.center));
      CHECK((pr.reference == pf.reference));
      CHECK(pr.length_x == pf.length_x);
      CHECK(pr.length_y == pf.length_y);
      // and every sample template, a curved base's too, through a report of it
      for (const Specimen& sp : samples) {
        INFO(sp.label << "'s report");
        FitResult r;
        r.type = kind->type(), r.fitted = sp.t->clone(), r.start = sp.t->clone();
        const FittedFeature f = parse_report(fit_report(r), "a report");
        REQUIRE(f.single);
        CHECK(f.single->base.type == sp.t->base.type);
        REQUIRE(f.single->parameters().size() == sp.t->parameters().size());
        CHECK((f.single->parameters() - sp.t->parameters()).cwiseAbs().maxCoeff() <= 1e-12 * S);
      }
    }
  }
}
