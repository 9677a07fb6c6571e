// Answers to trust: one decision rule from noise 0.02% to 3% of the patch, standard
// errors checked by simulation against the truth, warnings where a fit is at the edge of what the
// method can tell.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <functional>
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

// A tilted frame away from the origin, turned by `spin` about its normal, `k` times the unit.
Pose tilted(double spin, double k = 1) {
  const Vec3 n = Vec3(0.25, -0.15, 1).normalized();
  const Vec3 u = any_perpendicular(n);
  const Vec3 axis = std::cos(spin) * u + std::sin(spin) * n.cross(u);
  return Pose::from_axes(k * Vec3(3, -2, 5), n, axis);
}

// One generated shape of a type on a 16k x 16k patch ("none": a flat one).
struct Shape {
  std::string type; // expected recognition
  std::unique_ptr<FeatureTemplate> truth;
};

Shape make_shape(const std::string& type, double height, double spin, double k = 1) {
  const Pose pose = tilted(spin, k);
  const Patch patch = square_patch(pose, 16 * k);
  Shape s;
  s.type = type;
  if (type == "bump")
    s.truth = std::make_unique<BumpTemplate>(BumpParams{pose, height, 3.2 * k, 2.2 * k}, patch);
  else if (type == "ridge")
    s.truth = std::make_unique<RidgeTemplate>(RidgeParams{pose, height, 1.6 * k}, patch);
  else if (type == "step")
    s.truth = std::make_unique<StepTemplate>(StepParams{pose, height, 1.6 * k}, patch);
  else if (type == "hole")
    s.truth = std::make_unique<HoleTemplate>(HoleParams{pose, 3.0 * k, 2.0 * k, 0.0}, patch);
  else
    s.truth = std::make_unique<BumpTemplate>(BumpParams{pose, 0.0, 3.0 * k, 3.0 * k}, patch), s.type = "none";
  return s;
}

Geometry scan_of(const FeatureTemplate& t, double noise, unsigned seed, std::size_t points = 8000, double outliers = 0,
                 bool normals = false) {
  ScanOptions o;
  o.points = points, o.noise = noise, o.seed = seed, o.with_normals = normals, o.outlier_fraction = outliers;
  return sample_template(t, o, 90);
}

const FitResult& candidate(const Recognition& rec, TemplateType type) {
  for (const FitResult& c : rec.candidates)
    if (c.type == type) return c;
  throw std::logic_error("no such candidate");
}

bool warns(const FitResult& fit, const std::string& code) {
  for (const FitWarning& w : fit.warnings)
    if (w.code == code) return true;
  return false;
}

} // namespace

// A flat patch is none, a feature three noise levels tall is found and a hole at any noise, from
// noise 0.02% to 3% of the patch; at three sizes and turns, clean and with 5% stray points and a
// missing patch off the feature.
TEST_CASE("one decision from noise 0.02% to 3% of the patch", "[trust][decision]") {
  std::map<std::string, std::map<std::string, int>> confusion;
  int cases = 0;
  const struct {
    double k, spin, outliers;
    bool missing;
  } variants[] = {{1, 0.4, 0, false}, {0.3, 1.3, 0.05, true}, {25, 2.2, 0, true}};
  for (const auto& v : variants)
    for (double share : {0.0002, 0.001, 0.005, 0.01, 0.03}) {
      const double noise = share * 16 * v.k;
      for (const std::string type : {"none", "bump", "ridge", "step", "hole"}) {
        if (cases++ % test::suite_every()) continue;
        // a feature three noise levels tall (a hole: any noise)
        const Shape s = make_shape(type, 3 * noise, v.spin, v.k);
        Geometry scan = scan_of(*s.truth, noise, 11 + static_cast<unsigned>(cases), 8000, v.outliers);
        if (v.missing) { // a corner of the patch (an enclosed void would be a hole)
          const Pose pose = s.truth->pose();
          Geometry kept;
          for (const Point& p : scan.points)
            if ((pose.to_local(to_eigen(p)).head<2>() - Eigen::Vector2d(8, -8) * v.k).norm() > 4 * v.k)
              kept.points.push_back(p);
          scan = kept;
        }
        const Region region = prepare_region(scan);
        const Recognition rec = recognize(region);
        confusion[s.type][to_string(rec.type)]++;
        std::printf("size %5.1f noise %5.2f%%  %-5s -> %-5s  margin %8.1f (%s), none %8.1f%s\n", 16 * v.k, 100 * share,
                    s.type.c_str(), to_string(rec.type).c_str(), rec.margin.runner_up,
                    to_string(rec.margin.runner_up_type).c_str(), rec.margin.none, rec.ambiguous ? " ambiguous" : "");
        if (std::getenv("FFIT_TRUST_DEBUG"))
          for (const FitResult& c : rec.candidates)
            std::printf("      %-5s bic %10.1f  base %10.1f  void %8.1f  noise %.5f e %.4f  on a %s  %s\n",
                        to_string(c.type).c_str(), c.score.bic, c.base_score.bic, c.score.void_log_likelihood,
                        c.score.noise, c.score.contamination, to_string(c.fitted->base.type).c_str(),
                        c.failure.c_str());
        if (std::getenv("FFIT_TRUST_DEBUG"))
          for (const FitResult& c : rec.candidates) {
            const Eigen::VectorXd q = c.fitted->parameters();
            std::printf("        %s:", to_string(c.type).c_str());
            for (Eigen::Index i = 0; i < q.size(); ++i) std::printf(" %.4g", q[i]);
            std::printf("  support %zu  se", c.support);
            for (Eigen::Index i = 0; i < c.standard_errors.intrinsic.size(); ++i)
              std::printf(" %.3g", c.standard_errors.intrinsic[i]);
            std::printf("\n");
            const Eigen::VectorXd q0 = c.start->parameters();
            std::printf("        start:");
            for (Eigen::Index i = 0; i < q0.size(); ++i) std::printf(" %.4g", q0[i]);
            std::printf("\n");
          }
        INFO(s.type << " at noise " << 100 * share << "% on a patch of " << 16 * v.k);
        CHECK(to_string(rec.type) == s.type);
      }
    }
  test::print_confusion("Confusion matrix", confusion);
}

// TRUST-NOTES.md: over many noise seeds of one truth, |estimate - truth| <= 2 SE should hold
// about 95% of the time; far less says the errors are too small, far more too large. At noise 0.5%
// of the patch; `FFIT_COVERAGE_NOISE` (a share of the patch) runs it at another: at 2% the bump's,
// ridge's and step's fits are biased beyond their errors: the noise there is a large share of the
// surfaces' smallest radius of curvature, where orthogonal distances are biased (docs/accuracy.md,
// "Standard errors").
// The region's noise from sparse scans to scans far denser than their noise: where the noise
// exceeds the reach of a point's nearest neighbours, their planes see a sliver of it (a fifth of
// their reach: 12 times too little at 300,000 points and noise 2% of the patch), and the noise
// across the base plane is the one to take.
TEST_CASE("the region's noise from sparse scans to scans far denser than their noise", "[trust][noise]") {
  struct Case {
    std::string type;
    std::size_t points;
    double noise; // (the patch is 16 wide)
  };
  const std::vector<Case> cases{{"bump", 2000, 0.05},   {"step", 2000, 0.3},   {"none", 20000, 0.16},
                                {"ridge", 20000, 0.02}, {"bump", 300000, 0.3}, {"step", 300000, 0.48},
                                {"none", 300000, 0.3},  {"hole", 300000, 0.2}, {"ridge", 100000, 0.4}};
  std::size_t k = 0;
  for (const Case& c : cases) {
    if (k++ % test::suite_every()) continue;
    const Shape s = make_shape(c.type, 1.5, 0.4 * static_cast<double>(k), 1);
    const Region region = prepare_region(scan_of(*s.truth, c.noise, 40 + static_cast<unsigned>(k), c.points));
    const double read = region.noise * region.scale;
    INFO(c.type << ", " << c.points << " points, noise " << c.noise << ": read " << read << " (spacing "
                << region.spacing * region.scale << ")");
    CHECK(std::abs(read / c.noise - 1) < 0.2);
  }
}

TEST_CASE("two standard errors hold the truth 90-98% of the time, for each type", "[trust][coverage]") {
  const int seeds = 60;
  for (const std::string type : {"bump", "ridge", "step", "hole"}) {
    const double noise =
        (std::getenv("FFIT_COVERAGE_NOISE") ? std::atof(std::getenv("FFIT_COVERAGE_NOISE")) : 0.005) * 16;
    const Shape s = make_shape(type, 1.2, 0.4);
    const Eigen::VectorXd truth = s.truth->parameters();
    const std::vector<std::string> names = s.truth->parameter_names();
    const Vec3 truth_normal = s.truth->pose().normal();
    std::map<std::string, int> held;
    std::map<std::string, double> mean_se, mean_error;
    int total = 0, total_held = 0;
    for (int seed = 0; seed < seeds; seed += static_cast<int>(test::suite_every())) {
      const Region region = prepare_region(scan_of(*s.truth, noise, 1000 + static_cast<unsigned>(seed)));
      const FitResult fit = fit_template(region, template_type_from_string(type));
      REQUIRE(fit.found);
      if (noise <= 0.005 * 16) CHECK(!warns(fit, "noise_vs_curvature"));
      const Eigen::VectorXd q = fit.fitted->parameters();
      for (std::size_t i = 6; i < names.size(); ++i) {
        if (names[i] == "depth") continue;
        const double error = std::abs(q[static_cast<Eigen::Index>(i)] - truth[static_cast<Eigen::Index>(i)]);
        const double se = fit.standard_errors.intrinsic[static_cast<Eigen::Index>(i - 6)];
        const bool in = error <= 2 * se;
        held[names[i]] += in, total_held += in, ++total;
        mean_se[names[i]] += se, mean_error[names[i]] += error;
      }
      // the normal, sign-free for a hole
      const double c = std::abs(fit.fitted->pose().normal().dot(truth_normal));
      const double angle = std::acos(std::min(c, 1.0)) * 180 / M_PI;
      const bool in = angle <= 2 * fit.standard_errors.normal;
      held["normal"] += in, total_held += in, ++total;
      mean_se["normal"] += fit.standard_errors.normal, mean_error["normal"] += angle;
    }
    const double runs = std::ceil(static_cast<double>(seeds) / static_cast<double>(test::suite_every()));
    for (const auto& [name, count] : held)
      std::printf("%-5s %-10s held %5.1f%%   mean |error| %.5f   mean SE %.5f\n", type.c_str(), name.c_str(),
                  100 * count / runs, mean_error[name] / runs, mean_se[name] / runs);
    const double share = static_cast<double>(total_held) / total;
    std::printf("%-5s all        held %5.1f%% of %d\n", type.c_str(), 100 * share, total);
    INFO(type << ": two standard errors held the truth in " << 100 * share << "% of " << total);
    // a share is a statistic of the whole run: over every k-th seed alone (the sanitizers' subset,
    // 8 runs) its own spread is as wide as the band, so only the fits are checked there
    if (runs >= 30) {
      CHECK(share >= 0.90);
      CHECK(share <= 0.98);
    }
  }
}

TEST_CASE("experiment: a hole's rim errors against the point density and the shape", "[.experiment]") {
  for (const auto& [a, b] : std::vector<std::pair<double, double>>{{3, 2}, {3, 1.2}, {2, 2}, {4, 1.5}})
    for (std::size_t n : {4000, 16000}) {
      const Pose pose = tilted(0.4);
      const HoleTemplate truth(HoleParams{pose, a, b, 0.0}, square_patch(pose, 16));
      Eigen::VectorXd sum = Eigen::VectorXd::Zero(4), sum2 = Eigen::VectorXd::Zero(4), se = Eigen::VectorXd::Zero(4);
      const int runs = 30;
      for (int seed = 0; seed < runs; ++seed) {
        const Region region = prepare_region(scan_of(truth, 0.08, 500 + static_cast<unsigned>(seed), n));
        const FitResult fit = fit_template(region, TemplateType::hole);
        const auto& h = dynamic_cast<const HoleTemplate&>(*fit.fitted).params;
        const Vec3 d = pose.to_local(h.pose.center);
        Eigen::Vector4d e(h.radius_u - a, h.radius_v - b, d.x(), d.y());
        sum += e, sum2 += e.cwiseAbs2();
        se += Eigen::Vector4d(fit.standard_errors.intrinsic[0], fit.standard_errors.intrinsic[1],
                              fit.standard_errors.center, 0);
      }
      const Eigen::VectorXd mean = sum / runs, sd = (sum2 / runs - mean.cwiseAbs2()).cwiseSqrt();
      std::printf(
          "a %.1f b %.1f n %5zu: a bias %+.4f sd %.4f (SE %.4f)  b bias %+.4f sd %.4f (SE %.4f)  center sd %.4f %.4f "
          "(SE %.4f)\n",
          a, b, n, mean[0], sd[0], se[0] / runs, mean[1], sd[1], se[1] / runs, sd[2], sd[3], se[2] / runs);
    }
}

// The cases of the issue: an elliptic hole in a tilted 16 x 16 plate at noise 0.01 (0.06% of the
// patch, a good laser scanner) and a round one at noise 0.004 were recognized as none: every
// candidate's sigma was about 1.5 times the base plane's.
TEST_CASE("low-noise holes are holes", "[trust][decision]") {
  for (const auto& [a, b, noise] :
       std::vector<std::tuple<double, double, double>>{{3, 2, 0.01}, {2.5, 2.5, 0.004}, {4, 1.6, 0.0032}}) {
    const Pose pose = tilted(0.9);
    const HoleTemplate truth(HoleParams{pose, a, b, 0.0}, square_patch(pose, 16));
    const Region region = prepare_region(scan_of(truth, noise, 5));
    const Recognition rec = recognize(region);
    INFO("hole " << a << " x " << b << " at noise " << noise);
    REQUIRE(to_string(rec.type) == "hole");
    CHECK(!rec.ambiguous);
    const auto& h = dynamic_cast<const HoleTemplate&>(*candidate(rec, TemplateType::hole).fitted).params;
    CHECK(std::abs(h.radius_u / a - 1) < 0.02);
    CHECK(std::abs(h.radius_v / b - 1) < 0.02);
  }
}

// A feature that leaves more than a quarter of a point set's region off it is refused: a scan of a
// surface has most of its points on it (a curved sheet through uniform noise beats the plane by BIC).
TEST_CASE("strays in a cloud refuse a feature", "[trust][decision]") {
  const Pose pose = tilted(0.9);
  std::mt19937 rng(17);
  SECTION("a bump in a cloud of uniform noise of twice its points is refused") {
    const BumpTemplate bump(BumpParams{pose, 1.5, 3.2, 2.2}, square_patch(pose, 16));
    Geometry scan = scan_of(bump, 0.01, 3);
    std::uniform_real_distribution<double> u(-8, 8);
    for (int i = 0; i < 16000; ++i) scan.points.push_back(to_point(pose.to_world(Vec3(u(rng), u(rng), u(rng)))));
    const Recognition rec = recognize(prepare_region(scan));
    CHECK(to_string(rec.type) == "none");
    const FitResult& fit = candidate(rec, TemplateType::bump);
    CHECK(fit.failure.find("more than a quarter") != std::string::npos);
  }
}

// The residuals are scored on at most FitOptions::score_points of the region's points, the void
// counted over all of them: thinned to the same share, a hole's void weighs as much on a region
// three times denser (it weighed three times as much before).
TEST_CASE("a hole's void weighs the same whatever share of the region is scored", "[trust][decision]") {
  const Pose pose = tilted(0.9);
  const HoleTemplate truth(HoleParams{pose, 3.0, 2.0, 0.0}, square_patch(pose, 16));
  FitOptions options;
  options.score_points = 3000;
  std::vector<double> void_ll;
  for (std::size_t n : {3000, 9000}) {
    const FitResult fit = fit_template(prepare_region(scan_of(truth, 0.05, 8, n)), TemplateType::hole, options);
    INFO(n << " points");
    REQUIRE(fit.found);
    CHECK(fit.score.void_log_likelihood > 0);
    void_ll.push_back(fit.score.void_log_likelihood);
  }
  INFO("the void's log-likelihood on 3,000 points " << void_ll[0] << ", on 9,000 " << void_ll[1]);
  CHECK(void_ll[1] / void_ll[0] > 0.75);
  CHECK(void_ll[1] / void_ll[0] < 1.33);
}

// Cavities and grooves: with oriented normals the height is negative; on a bare point set the
// normal turns over and the height is positive (docs/templates.md). Sparse scans (400 points) and
// noisy ones (5% of the height) stay right.
TEST_CASE("cavities, grooves, sparse and noisy scans", "[trust][decision]") {
  struct Case {
    std::string type;
    double height, noise;
    std::size_t points;
    bool normals;
  };
  const std::vector<Case> cases = {{"bump", -1.5, 0.01, 8000, true},  {"bump", -1.5, 0.01, 8000, false},
                                   {"ridge", -1.2, 0.01, 8000, true}, {"ridge", -1.2, 0.01, 8000, false},
                                   {"bump", 1.5, 0.02, 400, false},   {"ridge", 1.2, 0.02, 400, false},
                                   {"bump", 1.5, 0.075, 8000, false}, {"ridge", 1.2, 0.06, 8000, false}};
  for (const Case& c : cases) {
    const Shape s = make_shape(c.type, c.height, 2.0);
    const Region region = prepare_region(scan_of(*s.truth, c.noise, 21, c.points, 0, c.normals));
    const Recognition rec = recognize(region);
    INFO(c.type << " of height " << c.height << ", " << c.points << " points, noise " << c.noise
                << (c.normals ? ", normals" : ""));
    REQUIRE(to_string(rec.type) == c.type);
    const FitResult& fit = candidate(rec, template_type_from_string(c.type));
    const Eigen::VectorXd truth = s.truth->parameters(), q = fit.fitted->parameters();
    const double expected = c.normals ? c.height : std::abs(c.height);
    CHECK(std::abs(q[6] / expected - 1) < 0.03);
    if (c.type == "bump") CHECK(std::abs(q[7] / truth[7] - 1) < 0.03);
    if (c.type == "ridge") CHECK(std::abs(q[7] / truth[7] - 1) < 0.03);
    const double normal =
        std::acos(std::clamp(fit.fitted->pose().normal().dot(s.truth->pose().normal()), -1.0, 1.0)) * 180 / M_PI;
    CHECK((c.normals || c.height > 0 ? normal : 180 - normal) < 1.5);
    std::printf("%-5s h %+.1f %5zu points noise %.3f%s: height %.4f (SE %.4f), %s %.4f (SE %.4f), normal %.2f deg%s\n",
                c.type.c_str(), c.height, c.points, c.noise, c.normals ? " normals" : "", q[6],
                fit.standard_errors.intrinsic[0], fit.fitted->parameter_names()[7].c_str(), q[7],
                fit.standard_errors.intrinsic[1], normal, fit.warnings.empty() ? "" : " (warned)");
  }
}

// The warnings: at the ends of the maps (the README's three_peaks example, tests/test_fit.cpp), a
// feature that the region cuts, few points on the feature, a fit that did not converge.
TEST_CASE("warnings say where a fit is at the edge of what it can tell", "[trust][warnings]") {
  const Shape s = make_shape("bump", 1.5, 0.4);
  const Geometry scan = scan_of(*s.truth, 0.02, 3);
  const Pose pose = s.truth->pose();
  SECTION("a region that cuts the bump through its middle") {
    Geometry half;
    for (const Point& p : scan.points)
      if (pose.to_local(to_eigen(p)).x() < 1.0) half.points.push_back(p);
    const FitResult fit = fit_template(prepare_region(half), TemplateType::bump);
    CHECK(warns(fit, "leaves_region"));
  }
  SECTION("a region that holds the whole bump") {
    const FitResult fit = fit_template(prepare_region(scan), TemplateType::bump);
    CHECK(fit.warnings.empty());
    CHECK(fit.support > 500); // the footprint holds 8.6% of the 8,000 points
  }
  SECTION("a sparse bump: few points on it") {
    const FitResult fit = fit_template(prepare_region(scan_of(*s.truth, 0.02, 3, 150)), TemplateType::bump);
    CHECK(warns(fit, "low_support"));
  }
  SECTION("noise near the crest's radius of curvature") {
    const Shape ridge = make_shape("ridge", 1.2, 0.4); // crest radius w^2 / 6h = 0.36
    const FitResult noisy = fit_template(prepare_region(scan_of(*ridge.truth, 0.32, 3)), TemplateType::ridge);
    CHECK(warns(noisy, "noise_vs_curvature"));
    const FitResult clean = fit_template(prepare_region(scan_of(*ridge.truth, 0.04, 3)), TemplateType::ridge);
    CHECK(!warns(clean, "noise_vs_curvature"));
  }
  SECTION("one iteration a stage") {
    FitOptions o;
    o.max_iterations = 1;
    const FitResult fit = fit_template(prepare_region(scan), TemplateType::bump, o);
    CHECK(warns(fit, "not_converged"));
  }
}
