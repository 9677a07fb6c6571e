// fitting/: the objective's gradient, and Algorithm 1 on a generated suite with known truth:
// every type at random poses, sizes and aspect ratios, with noise, and degraded copies with
// outliers and a missing quarter; features with other profiles; flat patches; real data.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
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

namespace {

double angle_deg(const Vec3& a, const Vec3& b, bool sign_free) {
  double c = a.normalized().dot(b.normalized());
  if (sign_free) c = std::abs(c);
  return std::acos(std::clamp(c, -1.0, 1.0)) * 180 / M_PI;
}

// A height field z = f(x, y) over the square patch of side L in a pose's frame, as a mesh.
Mesh height_field(const Pose& pose, double L, const std::function<double(double, double)>& f, int n = 160) {
  Geometry g = test::plane_grid(n, L);
  for (Point& p : g.points) p = to_point(pose.to_world(Vec3(p.x(), p.y(), f(p.x(), p.y()))));
  return to_mesh(g);
}

struct Case {
  std::string name;
  std::string type;                       // expected recognition
  std::unique_ptr<FeatureTemplate> truth; // null for shapes that are not a template
  double L = 10;
  bool degraded = false;
  Geometry scan;
};

// The generated suite, fixed seeds.
std::vector<Case> make_suite() {
  std::vector<Case> suite;
  std::mt19937 rng(20261213);
  std::uniform_real_distribution<double> u(0, 1);
  auto random_pose = [&](double L) {
    const double tilt = 30 * M_PI / 180 * u(rng), az = 2 * M_PI * u(rng);
    const Vec3 n(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
    const double spin = 2 * M_PI * u(rng);
    const Vec3 center(L * (u(rng) - 0.5), L * (u(rng) - 0.5), L * (u(rng) - 0.5));
    return Pose::from_axes(center, n, Vec3(std::cos(spin), std::sin(spin), 0.3 * (u(rng) - 0.5)));
  };
  auto options = [&](double L, bool degraded, const Pose& pose, double a, double b, bool hole) {
    ScanOptions o;
    o.points = 20000;                       // see the tolerances below for why not fewer
    o.noise = (0.003 + 0.007 * u(rng)) * L; // up to 1% of the patch
    o.seed = static_cast<unsigned>(rng());
    o.with_normals = false;
    if (degraded) {
      o.outlier_fraction = 0.10;
      // A missing quarter: the quadrant of the patch beyond the feature's center along +u, +v
      // (for a hole, the part of that quadrant outside 1.3 times its rim: a hole whose rim is
      // partly missing cannot be told from a larger hole).
      o.missing = [pose, a, b, hole](const Vec3& p) {
        const Vec3 l = pose.to_local(p);
        const bool quadrant = l.x() > 0 && l.y() > 0;
        return hole ? quadrant && std::pow(l.x() / a, 2) + std::pow(l.y() / b, 2) > 1.69 : quadrant;
      };
    }
    return o;
  };
  for (int k = 0; k < 30; ++k) {
    const bool degraded = k % 3 == 2;
    const double L = 10 + 10 * u(rng);
    const Pose pose = random_pose(L);
    Case c;
    c.L = L, c.degraded = degraded;
    const int kind = k < 12 ? 0 : (k < 21 ? 1 : 2);
    if (kind == 0) {
      BumpParams p;
      p.pose = pose;
      p.radius_u = (0.15 + 0.12 * u(rng)) * L;
      p.radius_v = p.radius_u / (1 + 2 * u(rng)); // aspect ratio up to 3
      p.height = (0.08 + 0.12 * u(rng)) * L;
      c.truth = std::make_unique<BumpTemplate>(p, test::square_patch(pose, L));
      c.type = "bump";
      c.scan = sample_template(*c.truth, options(L, degraded, pose, p.radius_u, p.radius_v, false), 90);
    } else if (kind == 1) {
      RidgeParams p;
      p.pose = pose;
      p.half_width = (0.08 + 0.1 * u(rng)) * L;
      p.height = (0.06 + 0.1 * u(rng)) * L;
      c.truth = std::make_unique<RidgeTemplate>(p, test::square_patch(pose, L));
      c.type = "ridge";
      c.scan = sample_template(*c.truth, options(L, degraded, pose, p.half_width, p.half_width, false), 90);
    } else {
      HoleParams p;
      p.pose = pose;
      p.radius_u = (0.12 + 0.1 * u(rng)) * L;
      p.radius_v = p.radius_u / (1 + 1.5 * u(rng));
      c.truth = std::make_unique<HoleTemplate>(p, test::square_patch(pose, L));
      c.type = "hole";
      c.scan = sample_template(*c.truth, options(L, degraded, pose, p.radius_u, p.radius_v, true), 90);
    }
    c.name = c.type + (degraded ? " degraded " : " clean ") + std::to_string(k);
    suite.push_back(std::move(c));
  }
  // Features whose profile is not docs/templates.md's, and flat patches.
  for (int k = 0; k < 12; ++k) {
    const bool degraded = k % 4 == 3;
    const double L = 12;
    const Pose pose = random_pose(L);
    Case c;
    c.L = L, c.degraded = degraded;
    const double h = 0.12 * L, a = 0.15 * L;
    std::function<double(double, double)> f;
    if (k < 4) {
      c.type = "bump", c.name = "gaussian bump " + std::to_string(k);
      f = [=](double x, double y) { return h * std::exp(-(x * x + 2 * y * y) / (2 * a * a / 4)); };
    } else if (k < 8) {
      c.type = "ridge", c.name = "cosine ridge " + std::to_string(k);
      f = [=](double, double y) { return std::abs(y) < a ? 0.5 * h * (1 + std::cos(M_PI * y / a)) : 0.0; };
    } else {
      c.type = "none", c.name = "flat " + std::to_string(k);
      f = [](double, double) { return 0.0; };
    }
    c.name += degraded ? " degraded" : " clean";
    c.scan = sample_surface(height_field(pose, L, f), options(L, degraded, pose, a, a, false));
    suite.push_back(std::move(c));
  }
  // Steps, up and down, with the ridges' sizes: drawn after the others, from their
  // own seed, so that the cases above stay what they were.
  rng.seed(20261216);
  for (int k = 0; k < 9; ++k) {
    const bool degraded = k % 3 == 2;
    const double L = 10 + 10 * u(rng);
    const Pose pose = random_pose(L);
    Case c;
    c.L = L, c.degraded = degraded;
    StepParams p;
    p.pose = pose;
    p.half_width = (0.08 + 0.1 * u(rng)) * L;
    p.height = (u(rng) < 0.5 ? -1 : 1) * (0.06 + 0.1 * u(rng)) * L;
    c.truth = std::make_unique<StepTemplate>(p, test::square_patch(pose, L));
    c.type = "step";
    c.scan = sample_template(*c.truth, options(L, degraded, pose, p.half_width, p.half_width, false), 90);
    // the truth in the canonical form the fit reports (its axis's sign sets the height's)
    template_kind(TemplateType::step).canonicalize(*c.truth, false);
    c.name = std::string("step") + (degraded ? " degraded " : " clean ") + std::to_string(k);
    suite.push_back(std::move(c));
  }
  return suite;
}

} // namespace

TEST_CASE("the stage objectives' gradients match central differences", "[fitting][gradient]") {
  BumpParams b;
  b.pose = Pose::from_axes(Vec3(0.2, 0.1, 0), Vec3(0.1, 0, 1).normalized(), Vec3(1, 0.5, 0));
  b.height = 1.2, b.radius_u = 2.5, b.radius_v = 1.5;
  Patch patch;
  patch.length_x = patch.length_y = 12;
  HoleParams h;
  h.pose = b.pose, h.radius_u = 2.5, h.radius_v = 1.6;
  StepParams st;
  st.pose = b.pose, st.height = -1.1, st.half_width = 1.8;
  for (int type = 0; type < 3; ++type) {
    std::unique_ptr<FeatureTemplate> truth;
    if (type == 0)
      truth = std::make_unique<BumpTemplate>(b, patch);
    else if (type == 1)
      truth = std::make_unique<HoleTemplate>(h, patch);
    else
      truth = std::make_unique<StepTemplate>(st, patch);
    ScanOptions o;
    o.points = 3000, o.noise = 0.05, o.seed = 3;
    const Region region = prepare_region(sample_template(*truth, o));
    for (Direction direction : {Direction::reverse, Direction::forward}) {
      FitOptions fo;
      fo.direction = direction;
      const auto start = start_template(region, truth->type());
      Eigen::VectorXd x0;
      const Objective f = stage_objective(region, *start, fo, 1, x0);
      x0.array() += 0.01; // away from the start, where nothing is special
      Eigen::VectorXd g(x0.size()), scratch(x0.size());
      f(x0, g);
      for (Eigen::Index k = 0; k < x0.size(); ++k) {
        const double step = 1e-6;
        Eigen::VectorXd xp = x0, xm = x0;
        xp[k] += step, xm[k] -= step;
        const double fd = (f(xp, scratch) - f(xm, scratch)) / (2 * step);
        INFO(truth->name() << " " << to_string(direction) << " parameter " << k << ": analytic " << g[k]
                           << " differences " << fd);
        // frozen closest points make the gradient exact almost everywhere; a difference step
        // that changes a nearest neighbour shows as a small mismatch
        CHECK(std::abs(fd - g[k]) <= 2e-3 * std::max(1.0, std::abs(g[k])) + 1e-4);
      }
    }
  }
}

// The tolerances: 2% (clean) / 5% (degraded) relative for the intrinsic parameters, 2
// degrees for normal and axis (the axis of a near-circular bump or hole, aspect below 1.2,
// excepted), the center within 2% of the patch. Measured on this suite (42 shapes, 20,000 points
// a shape): worst bump 1.6% clean, 2.9% degraded, axis 1.4 degrees; ridge 0.8% / 0.3%;
// hole 1.4% / 0.7%. At 8,000 points the bumps missed (axes up to 3.1 degrees, a narrow degraded
// bump 6.2%): the Cramer-Rao bound of a bump's axis at noise 1% of the patch, 8,000 points and
// aspect 1.9 is about 1 degree (docs/accuracy.md, "The generated suite's margin", works it out), so 2 degrees was two
// standard deviations; 20,000 points on the patch puts it at three.
struct Tolerance {
  double clean, degraded, axis_deg;
};
constexpr Tolerance issue3{0.02, 0.05, 2.0};

TEST_CASE("recognition and parameter recovery on the generated suite", "[fitting][suite]") {
  const std::vector<Case> suite = make_suite();
  REQUIRE(suite.size() >= 40);
  std::map<std::string, std::map<std::string, int>> confusion;
  int correct = 0;
  double total_time = 0;
  const std::size_t every = test::suite_every();
  for (std::size_t index = 0; index < suite.size(); index += every) {
    const Case& c = suite[index];
    const Region region = prepare_region(c.scan, "region", test::engine());
    RecognizeOptions options;
    options.fit.engine = test::engine();
    const Recognition rec = recognize(region, options);
    total_time += rec.time_s;
    confusion[c.type][to_string(rec.type)]++;
    correct += to_string(rec.type) == c.type;
    INFO(c.name);
    CHECK(to_string(rec.type) == c.type);
    // one feature a region: never said to be more, nor too few points
    for (const FitWarning& w : rec.warnings) CHECK(w.code == "");
    if (!c.truth) continue;
    const FitResult* fit = nullptr;
    for (const FitResult& r : rec.candidates)
      if (to_string(r.type) == c.type) fit = &r;
    REQUIRE(fit);
    const Tolerance t = issue3;
    const double tol = c.degraded ? t.degraded : t.clean;
    const Eigen::VectorXd truth = c.truth->parameters(), got = fit->fitted->parameters();
    const std::vector<std::string> names = c.truth->parameter_names();
    const Pose tp = c.truth->pose(), fp = fit->fitted->pose();
    double worst = 0;
    std::string worst_name;
    for (std::size_t i = 6; i < names.size(); ++i) {
      if (names[i] == "depth") continue;
      if (names[i] ==
          "chamfer") { // none in the truth: none measured (refine_wall), or one within 2% of the minor radius
        INFO(c.name << ": chamfer " << got[static_cast<Eigen::Index>(i)] << " measured where the truth has none");
        CHECK(got[static_cast<Eigen::Index>(i)] <= 0.02 * truth[7]);
        continue;
      }
      const double error = got[static_cast<Eigen::Index>(i)] / truth[static_cast<Eigen::Index>(i)] - 1;
      if (std::abs(error) > worst) worst = std::abs(error), worst_name = names[i];
      INFO(names[i] << ": truth " << truth[static_cast<Eigen::Index>(i)] << " fitted "
                    << got[static_cast<Eigen::Index>(i)]);
      CHECK(std::abs(error) <= tol);
    }
    std::printf(
        "%-22s recognized %-5s  worst parameter error %5.2f%% (%-10s)  normal %5.2f deg  axis %5.2f deg  sigma %.4f  "
        "%.0f ms\n",
        c.name.c_str(), to_string(rec.type).c_str(), 100 * worst, worst_name.c_str(),
        angle_deg(fp.normal(), tp.normal(), c.type == "hole"), angle_deg(fp.axis(), tp.axis(), true), fit->sigma,
        1e3 * rec.time_s);
    CHECK(angle_deg(fp.normal(), tp.normal(), c.type == "hole") <= 2.0); // a hole has no up
    const Vec3 offset = fp.center - tp.center;
    if (c.type == "ridge" || c.type == "step") {
      CHECK(angle_deg(fp.axis(), tp.axis(), true) <= t.axis_deg);
      // a ridge's or step's center may slide along its axis
      CHECK((offset - offset.dot(tp.axis()) * tp.axis()).norm() <= 0.02 * c.L);
    } else {
      CHECK(offset.norm() <= 0.02 * c.L);
      const double aspect = truth[7] / truth[8];
      const double ab = c.type == "hole" ? truth[6] / truth[7] : aspect;
      INFO("aspect ratio " << ab);
      if (ab > 1.2) CHECK(angle_deg(fp.axis(), tp.axis(), true) <= t.axis_deg);
    }
  }
  std::printf("\nConfusion matrix (rows: truth, columns: recognized), %zu shapes, %d correct, %.2f s recognizing:\n",
              (suite.size() + every - 1) / every, correct, total_time);
  std::printf("%8s %6s %6s %6s %6s %6s\n", "", "bump", "ridge", "hole", "step", "none");
  for (const char* t : {"bump", "ridge", "hole", "step", "none"})
    std::printf("%8s %6d %6d %6d %6d %6d\n", t, confusion[t]["bump"], confusion[t]["ridge"], confusion[t]["hole"],
                confusion[t]["step"], confusion[t]["none"]);
}

TEST_CASE("the paper's direction answers on every type and region, with found: false at worst",
          "[fitting][suite][forward]") {
  // 15 scans (bumps, ridges, holes in sheets and through plates, steps, flat plates; 1,600 to
  // 6,000 points at random poses and sizes, noise 0 to 1% of the patch) and plates of 15 and 40
  // points: every type fitted with the paper's objective and recognized, none throwing (a bump of
  // radius 1 on an 8 x 8 plate closed the hole's disk into a slit of no area, and M(T^O, R) of
  // it threw); the bumps, ridges and steps recognized as what they are
  std::mt19937 rng(20261224);
  std::uniform_real_distribution<double> u(0, 1);
  int right = 0, told = 0;
  const auto every = test::suite_every();
  for (int k = 0; k < 17; ++k) {
    const double L = 8 + 8 * u(rng);
    const Pose pose =
        Pose::from_axes(Vec3(L * (u(rng) - 0.5), 0, 0),
                        Vec3(0.3 * (u(rng) - 0.5), 0.3 * (u(rng) - 0.5), 1).normalized(), Vec3(1, u(rng) - 0.5, 0));
    Patch patch;
    patch.center = pose.center, patch.reference = pose.axis(), patch.length_x = patch.length_y = L;
    ScanOptions o;
    o.points = k >= 15 ? (k == 15 ? 15 : 40) : 1600 + static_cast<std::size_t>(4400 * u(rng));
    o.noise = (k % 3 == 0 ? 0.0 : 0.01 * u(rng)) * L;
    o.seed = static_cast<unsigned>(rng());
    o.with_normals = false;
    std::unique_ptr<FeatureTemplate> truth;
    std::string type;
    const double a = (0.1 + 0.15 * u(rng)) * L, b = a / (1 + u(rng)), h = (0.05 + 0.15 * u(rng)) * L;
    switch (k >= 15 ? 5 : k % 6) {
      case 0:
        truth = std::make_unique<BumpTemplate>(BumpParams{pose, h, a, b}, patch), type = "bump";
        break;
      case 1:
        truth = std::make_unique<RidgeTemplate>(RidgeParams{pose, h, b}, patch), type = "ridge";
        break;
      case 2:
        truth = std::make_unique<HoleTemplate>(HoleParams{pose, a, b, 0.0}, patch), type = "hole";
        break;
      case 3:
        truth = std::make_unique<HoleTemplate>(HoleParams{pose, a, b, 0.5 * a}, patch), type = "hole";
        break;
      case 4:
        truth = std::make_unique<StepTemplate>(StepParams{pose, h, b}, patch), type = "step";
        break;
      default:
        truth = std::make_unique<BumpTemplate>(BumpParams{pose, 0.0, a, a}, patch), type = "none";
        break;
    }
    if (static_cast<std::size_t>(k) % every != 0) continue;
    INFO("scan " << k << ": a " << type << " on a patch of " << L << ", " << o.points << " points, noise " << o.noise);
    const Region region = prepare_region(sample_template(*truth, o, 90), "scan");
    FitOptions fo;
    fo.direction = Direction::forward;
    for (TemplateType t : region_types()) {
      INFO("the " << to_string(t) << " fitted");
      FitResult f;
      CHECK_NOTHROW(f = fit_template(region, t, fo));
      if (f.fitted) CHECK(f.fitted->parameters().allFinite());
    }
    RecognizeOptions ro;
    ro.fit.direction = Direction::forward;
    Recognition r;
    CHECK_NOTHROW(r = recognize(region, ro));
    if (type == "bump" || type == "ridge" || type == "step") {
      ++told;
      CHECK(to_string(r.type) == type);
      right += to_string(r.type) == type;
    }
  }
  std::printf("\nthe paper's direction: %d of %d bumps, ridges and steps recognized\n", right, told);
}

TEST_CASE("the paper's experiment: on a bump the bump's sigma is several times the ridge's smaller",
          "[fitting][paper]") {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3::Zero(), Vec3::UnitZ(), Vec3::UnitX());
  p.height = 2.0, p.radius_u = 3.0, p.radius_v = 2.5;
  Patch patch;
  patch.length_x = patch.length_y = 16;
  ScanOptions o;
  o.points = 8000, o.noise = 0.05, o.seed = 7;
  const Region region = prepare_region(sample_template(BumpTemplate(p, patch), o));
  const Recognition rec = recognize(region);
  double bump = 0, ridge = 0;
  for (const FitResult& c : rec.candidates) {
    if (c.type == TemplateType::bump) bump = c.sigma;
    if (c.type == TemplateType::ridge) ridge = c.sigma;
  }
  std::printf("\npaper's experiment: sigma bump %.4f, ridge %.4f, ratio %.1f (paper: 0.857 vs 4.311, 5.0)\n", bump,
              ridge, ridge / bump);
  CHECK(to_string(rec.type) == "bump");
  CHECK(ridge / bump >= 3.0);
}

// The README's example of a warning: the peak is a cone, not docs/templates.md's profile,
// and the sphere holds only its top, so the fit runs to the ends of its maps and says so.
TEST_CASE("a real scan: a peak of CGAL's three_peaks is a bump at its bounds", "[fitting][data]") {
  const Geometry peaks = read_geometry(test::data_file("cgal/three_peaks.off"));
  const Geometry region_geometry = select_region(peaks, Roi::parse("sphere:-4.5,6,13,5.5"), "three_peaks.off");
  const Region region = prepare_region(region_geometry);
  const Recognition rec = recognize(region);
  REQUIRE(to_string(rec.type) == "bump");
  const FitResult* bump = &rec.candidates[0];
  const auto& p = dynamic_cast<const BumpTemplate&>(*bump->fitted).params;
  // Measured: center (-4.28, 6.13, 12.85), normal (-0.075, -0.997, 0.002) (the peaks point
  // along -y from the sheet at y = 7.16), radius about 5, sigma 0.39 against a plane's 0.77. The
  // height (about 20) is the profile's, not the cone's (about 14); with other starts the normal
  // came 4.4 to 7.7 degrees off -y: a fit at its bounds.
  CHECK(angle_deg(p.pose.normal(), Vec3(0, -1, 0), false) < 10);
  CHECK(std::abs(p.pose.center.x() + 4.3) < 0.5);
  CHECK(std::abs(p.pose.center.z() - 12.85) < 0.5);
  CHECK(bump->sigma < 0.6 * rec.plane_sigma);
  int at_bound = 0;
  for (const FitWarning& w : bump->warnings) at_bound += w.code == "at_bound";
  CHECK(at_bound >= 2); // the height and the radii at the ends of their maps
}

// The README's main job: a real scan whose answer is known. CGAL's cube.pwn holds
// 50,000 points with normals sampled exactly off a machined block; its top falls from z 0.3718
// (every upward point of the raised part) to 0.3205 (every one of the rest) at an edge along x at
// y 0.2563 (its wall's points lie at y 0.2555 to 0.2563). Boxes of several sizes about the edge,
// the scan itself, every second point, and noise of 0.02% of the box along the normals. (The
// raised part is a rib 0.05 wide at x = 0: below y 0.205 its other wall comes in, and a box that
// holds it holds two steps. In the narrowest box, y 0.22 to 0.29, the region's base plane lies
// across both levels 57 degrees off: the step's start fits its plane again about its own normal.)
TEST_CASE("a real scan with a known answer: the edge on cube.pwn's top is a step of -0.0513", "[fitting][data]") {
  const Geometry cube = read_geometry(test::data_file("cgal/cube.pwn"));
  REQUIRE(cube.points.size() == 50000);
  int cases = 0, index = 0;
  const auto every = static_cast<int>(test::suite_every());
  for (double half_x : {0.06, 0.09, 0.12})
    for (const auto& [y0, y1] :
         {std::pair{0.2, 0.32}, std::pair{0.21, 0.31}, std::pair{0.215, 0.30}, std::pair{0.22, 0.29}})
      for (int variant = 0; variant < 3; ++variant) {
        if (index++ % every) continue;
        Geometry scan = cube;
        if (variant == 1) { // every second point
          Geometry half;
          for (std::size_t i = 0; i < cube.points.size(); i += 2)
            half.points.push_back(cube.points[i]), half.normals.push_back(cube.normals[i]);
          scan = half;
        } else if (variant == 2) { // noise 0.02% of the box's long side along the (unoriented) normals
          std::mt19937 random(static_cast<unsigned>(100 * half_x + 1000 * y0));
          std::normal_distribution<double> gauss(0, 0.0002 * 2 * half_x);
          for (std::size_t i = 0; i < scan.points.size(); ++i) scan.points[i] += gauss(random) * scan.normals[i];
        }
        char box[120];
        std::snprintf(box, sizeof box, "box:%g,%g,0.25,%g,%g,0.45", -half_x, y0, half_x, y1);
        const Region region = prepare_region(select_region(scan, Roi::parse(box), "cube.pwn"), "cube.pwn");
        const Recognition rec = recognize(region);
        INFO(box << ", variant " << variant << ": " << region.points.size() << " points");
        CHECK(to_string(rec.type) == "step");
        const FitResult* step = nullptr;
        for (const FitResult& c : rec.candidates)
          if (c.type == TemplateType::step) step = &c;
        REQUIRE(step);
        const auto& f = dynamic_cast<const StepTemplate&>(*step->fitted).params;
        const Vec3 n = f.pose.normal();
        const double lower = f.pose.center.z(), upper = lower + f.height * n.z();
        std::printf("%-36s %d %5zu points: %-5s step found %d height %.5f levels %.4f %.4f y %.4f runner-up %s %.1f\n",
                    box, variant, region.points.size(), to_string(rec.type).c_str(), step->found, f.height, lower,
                    upper, f.pose.center.y(), to_string(rec.margin.runner_up_type).c_str(), rec.margin.runner_up);
        INFO("levels " << lower << " and " << upper << ", height " << f.height << ", center "
                       << f.pose.center.transpose());
        CHECK(std::abs(std::abs(f.height) / 0.0513 - 1) < 0.02);
        CHECK(std::abs(std::min(lower, upper) - 0.3205) < 0.001);
        CHECK(std::abs(std::max(lower, upper) - 0.3718) < 0.001);
        CHECK(std::abs(f.pose.center.y() - 0.2563) < 0.002);
        CHECK(angle_deg(n, Vec3(0, 0, 1), true) < 2);
        CHECK(angle_deg(f.pose.axis(), Vec3(1, 0, 0), true) < 2);
        ++cases;
      }
  CHECK(cases == (36 + every - 1) / every);
}

// A step's start: the slope of the points' least-squares plane ran along this step's axis (the
// robust base plane lay across both levels at a tilt of its own), and the fit ended flat with a
// half-width of 6; the start searches the directions instead.
TEST_CASE("a step up and a step down on a tilted plate are fitted from their starts", "[fitting][step]") {
  for (double h : {1.5, -1.5}) {
    StepParams p;
    p.pose = Pose::from_axes(Vec3(1, 2, 3), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.3, 0));
    p.height = h, p.half_width = 1.2;
    Patch patch;
    patch.center = p.pose.center, patch.reference = p.pose.axis(), patch.length_x = patch.length_y = 14;
    ScanOptions o;
    o.points = 20000, o.noise = 0.05, o.seed = 3, o.with_normals = false;
    const Region region = prepare_region(sample_template(StepTemplate(p, patch), o));
    const FitResult r = fit_template(region, TemplateType::step);
    StepTemplate truth(p, patch);
    template_kind(TemplateType::step).canonicalize(truth, false);
    const auto& f = dynamic_cast<const StepTemplate&>(*r.fitted).params;
    INFO("truth height " << truth.params.height << " fitted " << f.height << ", half-width " << f.half_width);
    CHECK(r.found);
    CHECK(std::abs(f.height / truth.params.height - 1) < 0.02);
    CHECK(std::abs(f.half_width / truth.params.half_width - 1) < 0.02);
    CHECK(angle_deg(f.pose.normal(), truth.params.pose.normal(), false) < 1);
    CHECK(angle_deg(f.pose.axis(), truth.params.pose.axis(), false) < 1);
  }
}

// The faces are kept for the distances. The surface a mesh's region holds is cut
// to the region: exactly by a box (a tilted square's part inside it has the area of its
// projection over the cosine), to a tenth of the samples' spacing by a sphere; the region's
// distances are then to that surface, not to its samples.
TEST_CASE("a mesh's region keeps its surface, cut to the region, for its distances", "[kernel][roi]") {
  Geometry tilted; // z = 1 + x / 2 over [-5, 5]^2, two triangles
  tilted.points = {{-5, -5, -1.5}, {5, -5, 3.5}, {5, 5, 3.5}, {-5, 5, -1.5}};
  tilted.faces = {{0, 1, 2}, {0, 2, 3}};
  RegionSampling how;
  Geometry surface;
  const Roi box = Roi::parse("box:-1,-2,-10,3,1,10");
  const Geometry g = region_of(tilted, box, "tilted.off", 20000, &how, &surface);
  CHECK(how.surface_area == Approx(12 * std::sqrt(1.25)).epsilon(1e-12));
  CHECK(how.surface_faces == surface.faces.size());
  for (const Point& p : surface.points) // (a corner made by one plane rounds on the others')
    CHECK(((to_eigen(p) - box.min).minCoeff() >= -1e-12 && (box.max - to_eigen(p)).minCoeff() >= -1e-12));
  CHECK(g.points.size() > 1000);
  // a box that cuts the plane's heights too: z >= 1 keeps x >= 0, so x from 0 to 4 and y from -2 to 1
  region_of(tilted, Roi::parse("box:-4,-2,1,4,1,10"), "tilted.off", 20000, &how, &surface);
  CHECK(how.surface_area == Approx(4 * 3 * std::sqrt(1.25)).epsilon(1e-12));
  for (const Point& p : surface.points) CHECK(p.z() >= 1 - 1e-12);

  // a sphere about a point of the plane: a disk of radius 2, to the cut's tolerance
  Geometry square;
  square.points = {{-5, -5, 1}, {5, -5, 1}, {5, 5, 1}, {-5, 5, 1}};
  square.faces = {{0, 1, 2}, {0, 2, 3}};
  const Roi sphere = Roi::parse("sphere:1,0,1,2");
  const Geometry samples = region_of(square, sphere, "square.off", 20000, &how, &surface);
  CHECK(std::abs(how.surface_area - 4 * M_PI) < 0.01 * 4 * M_PI);
  const double tolerance = 0.1 * std::sqrt(100.0 / 20000);
  for (const Point& p : surface.points) CHECK((to_eigen(p) - Vec3(1, 0, 1)).norm() <= 2 + 2 * tolerance);

  // the region measures to the surface: a point above it between the samples is as far from it
  // as it is high; from the samples alone it is farther
  const Region region = prepare_region(samples, "square.off", Engine::cgal, &surface);
  CHECK(region.surface_faces == surface.faces.size());
  const Region points_only = prepare_region(samples, "square.off");
  CHECK(points_only.surface_faces == 0);
  double worst_surface = 0, worst_points = 0;
  for (int k = 0; k < 200; ++k) {
    const double r = 1.9 * (k % 7) / 7.0, a = 0.1 * k; // within the disk of radius 2
    const Vec3 q(1 + r * std::cos(a), r * std::sin(a), 1.01);
    worst_surface = std::max(worst_surface, std::abs(region.tree->distance(region.to_local(q)) * region.scale - 0.01));
    worst_points = std::max(worst_points,
                            std::abs(points_only.tree->distance(points_only.to_local(q)) * points_only.scale - 0.01));
  }
  CHECK(worst_surface < 1e-12);
  CHECK(worst_points > 1e-3); // the samples are about 0.07 apart
  // a point set has none
  Geometry cloud;
  cloud.points = samples.points;
  region_of(cloud, Roi{}, "cloud.xyz", 20000, &how, &surface);
  CHECK(surface.faces.empty());
  CHECK(how.surface_faces == 0);
}

// Only a recognition's winner is measured exactly against its dense T^I; the others,
// which could not win, skip it: nothing the decision reads changes, and their sigma from their own
// surface stays near the exact one. On a bump, a hole and a plain plate, each at two noise levels.
TEST_CASE("a hopeless candidate's exact measures are skipped without changing the decision", "[fitting][early]") {
  Patch patch;
  patch.length_x = patch.length_y = 16;
  std::vector<std::unique_ptr<FeatureTemplate>> shapes;
  BumpParams b;
  b.pose = Pose::from_axes(Vec3(0.5, -0.3, 0.2), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.5, 0));
  b.height = 1.5, b.radius_u = 3, b.radius_v = 1.8;
  shapes.push_back(std::make_unique<BumpTemplate>(b, patch));
  HoleParams h;
  h.pose = Pose::from_axes(Vec3(0, 0, 0), Vec3(0, 0.3, 1).normalized(), Vec3(1, 0, 0));
  h.radius_u = 2.5, h.radius_v = 1.6;
  shapes.push_back(std::make_unique<HoleTemplate>(h, patch));
  b.height = 0; // a plate: no feature
  shapes.push_back(std::make_unique<BumpTemplate>(b, patch));
  const std::vector<std::string> expected = {"bump", "hole", "none"};
  int stopped = 0;
  for (std::size_t k = 0; k < shapes.size(); ++k)
    for (double noise : {0.01, 0.08}) {
      const FeatureTemplate* truth = shapes[k].get();
      ScanOptions o;
      o.points = 6000, o.noise = noise, o.seed = 11;
      const Region region = prepare_region(sample_template(*truth, o));
      RecognizeOptions exact;
      exact.fit.stop_hopeless = false;
      const Recognition a = recognize(region), x = recognize(region, exact);
      INFO(expected[k] << " at noise " << noise);
      CHECK(to_string(a.type) == expected[k]);
      CHECK(a.type == x.type);
      CHECK(a.margin.runner_up == x.margin.runner_up);
      REQUIRE(a.candidates.size() == x.candidates.size());
      for (std::size_t i = 0; i < a.candidates.size(); ++i) {
        const FitResult &c = a.candidates[i], &e = x.candidates[i];
        INFO(to_string(c.type));
        CHECK(c.found == e.found);
        CHECK(c.score.bic == e.score.bic);
        CHECK((c.fitted->parameters() - e.fitted->parameters()).cwiseAbs().maxCoeff() == 0);
        CHECK_FALSE(e.stopped_early);
        CHECK(c.stopped_early == (c.type != a.type));
        if (!c.stopped_early) {
          CHECK(c.sigma ==
                Approx(e.sigma).epsilon(1e-9)); // (its local template recomputed from the world one: rounding)
          continue;
        }
        ++stopped;
        const double winner = a.type ? a.none.bic - a.margin.none : a.none.bic;
        CHECK(c.stop_bound == Approx(winner).epsilon(1e-12));
        CHECK_FALSE(c.score.bic < c.stop_bound);
        // the first-order distances to its own surface (continued beyond its patch as its base)
        // against the exact ones to its mesh (which ends at the patch: the points beyond it add
        // their distance to its edge, 0.011 in quadrature here, half the sigma at noise 0.01)
        INFO("sigma " << c.sigma << " exact " << e.sigma << " mdhd_reverse " << c.mdhd_reverse << " exact "
                      << e.mdhd_reverse);
        CHECK(c.sigma <= 1.05 * e.sigma);
        if (expected[k] != "bump") CHECK(std::abs(c.sigma / noise - 1) < 0.03); // (a flat plate: the noise itself)
      }
    }
  CHECK(stopped == 2 * (3 + 3 + 4)); // (every candidate but the winner: on the plate every type)
}

// FitOptions::gauss_newton_start (off by default, benchmarks/REPORT.md measures it): each stage's
// BFGS from a Gauss-Newton inverse Hessian takes a scan's own type to the same optimum in fewer
// evaluations, on a bump and a ridge at two noise levels.
TEST_CASE("a Gauss-Newton start reaches the same fit in fewer evaluations", "[fitting][gauss-newton]") {
  Patch patch;
  patch.length_x = patch.length_y = 16;
  const Pose tilted = Pose::from_axes(Vec3(0.5, -0.3, 0.2), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.5, 0));
  BumpParams b;
  b.pose = tilted, b.height = 1.5, b.radius_u = 3, b.radius_v = 1.8;
  const BumpTemplate bump(b, patch);
  const RidgeTemplate ridge(RidgeParams{tilted, 1.2, 2.0}, patch);
  for (const FeatureTemplate* truth :
       {static_cast<const FeatureTemplate*>(&bump), static_cast<const FeatureTemplate*>(&ridge)})
    for (double noise : {0.01, 0.05}) {
      ScanOptions o;
      o.points = 8000, o.noise = noise, o.seed = 17;
      const Region region = prepare_region(sample_template(*truth, o));
      FitOptions gn;
      gn.gauss_newton_start = true;
      const TemplateType type = truth == &bump ? TemplateType::bump : TemplateType::ridge;
      const FitResult a = fit_template(region, type), g = fit_template(region, type, gn);
      INFO(truth->name() << " at noise " << noise << ": " << a.evaluations << " evaluations, " << g.evaluations
                         << " from Gauss-Newton");
      REQUIRE(a.found);
      REQUIRE(g.found);
      CHECK(g.evaluations < a.evaluations);
      const Eigen::VectorXd p = a.fitted->parameters(), q = g.fitted->parameters();
      for (Eigen::Index k = 6; k < p.size(); ++k) CHECK(std::abs(q[k] / p[k] - 1) < 1e-3); // (the intrinsics)
      CHECK((q.head<3>() - p.head<3>()).norm() < 1e-3 * patch_size(region.patch) * region.scale);
    }
}
