// Where recognition cannot tell, it says so: too few points for any choice, a region holding
// several features, and a hole's void with stray points in it still a hole.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "ffit/fitting/fit.h"
#include "ffit/templates/shapes.h"
#include "support.h"

using namespace ffit;

namespace {

bool warns(const Recognition& r, const std::string& code) {
  for (const FitWarning& w : r.warnings)
    if (w.code == code) return true;
  return false;
}

// A flat plate of side L in the z = 0 plane with features added by `height`, `n` points, noise `s`.
Geometry plate(std::size_t n, double L, double s, unsigned seed, const std::function<double(double, double)>& height) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-L / 2, L / 2);
  std::normal_distribution<double> noise(0, s);
  Geometry g;
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(rng), y = u(rng);
    g.points.emplace_back(x, y, height(x, y) + noise(rng));
  }
  return g;
}

double bump(double x, double y, double cx, double cy, double h, double a, double b) {
  const double r2 = std::pow((x - cx) / a, 2) + std::pow((y - cy) / b, 2);
  return r2 < 1 ? h * std::pow(1 - r2, 3) : 0.0;
}

} // namespace

TEST_CASE("too few points for any choice are said as such, whatever they hold", "[told][robustness]") {
  // 10 to 60 points: clouds in a cube, noisy plates, a plate with a bump; each either none or
  // flagged too_few_points and ambiguous, never a decisive feature; 300 points of a bump: decided
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-1, 1);
  int flagged = 0, cases = 0;
  for (std::size_t n : {10, 15, 20, 30, 45, 60}) {
    for (int kind = 0; kind < 3; ++kind) {
      Geometry g;
      if (kind == 0)
        for (std::size_t i = 0; i < n; ++i) g.points.emplace_back(u(rng), u(rng), u(rng));
      else
        g = plate(n, 8, 0.02, static_cast<unsigned>(rng()),
                  [&](double x, double y) { return kind == 2 ? bump(x, y, 0, 0, 1.5, 2, 1.5) : 0.0; });
      INFO(n << " points, " << (kind == 0 ? "a cloud" : kind == 1 ? "a plate" : "a bump"));
      const Recognition r = recognize(prepare_region(g, "few"));
      ++cases;
      CHECK((!r.type || (r.ambiguous && warns(r, "too_few_points"))));
      flagged += warns(r, "too_few_points");
    }
  }
  CHECK(flagged >= cases / 2);
  const Recognition enough = recognize(prepare_region(
      plate(300, 8, 0.02, 5, [](double x, double y) { return bump(x, y, 0, 0, 1.5, 2, 1.5); }), "enough"));
  CHECK(to_string(enough.type) == "bump");
  CHECK(!warns(enough, "too_few_points"));
}

TEST_CASE("a region holding two features is said to; one holding one is not", "[told][robustness]") {
  // two bumps, two ridges, or a bump and a ridge, 8 to 30 apart on long plates, at noise 0 to 1%
  // of the feature's size: the heavier feature recognized and "several_features" said, naming the
  // other's place; the same plates with one feature: not said
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(0, 1);
  const auto every = test::suite_every();
  int said = 0, pairs = 0;
  for (int k = 0; k < 8; ++k) {
    const double apart = 8 + 22 * u(rng), h = 0.8 + 0.6 * u(rng), a = 1.6 + 0.8 * u(rng), noise = 0.01 * h * u(rng);
    const double L = apart + 4 * a;
    const int kind = k % 3;
    const unsigned seed = static_cast<unsigned>(rng());
    if (static_cast<std::size_t>(k) % every != 0) continue;
    const auto first = [&](double x, double y) {
      return kind == 1 ? (std::abs(x + apart / 2) < a ? h * std::pow(1 - std::pow((x + apart / 2) / a, 2), 3) : 0.0)
                       : bump(x, y, -apart / 2, 0, h, a, 0.8 * a);
    };
    const auto second = [&](double x, double y) {
      return kind == 0 ? bump(x, y, apart / 2, 0, 0.8 * h, 0.9 * a, 0.7 * a)
                       : (std::abs(x - apart / 2) < 0.7 * a
                              ? 0.8 * h * std::pow(1 - std::pow((x - apart / 2) / (0.7 * a), 2), 3)
                              : 0.0);
    };
    // a strip L long and 2.5 a wide
    Geometry g, one;
    std::mt19937 r2(seed);
    std::uniform_real_distribution<double> ux(-L / 2, L / 2), uy(-1.25 * a, 1.25 * a);
    std::normal_distribution<double> e(0, std::max(noise, 1e-9));
    for (int i = 0; i < 6000; ++i) {
      const double x = ux(r2), y = uy(r2), z = e(r2);
      g.points.emplace_back(x, y, first(x, y) + second(x, y) + z);
      one.points.emplace_back(x, y, first(x, y) + z);
    }
    INFO("pair " << k << ": "
                 << (kind == 0   ? "two bumps"
                     : kind == 1 ? "two ridges"
                                 : "a bump and a ridge")
                 << " " << apart << " apart, noise " << noise);
    const Recognition both = recognize(prepare_region(g, "two"));
    ++pairs;
    CHECK(both.type);
    CHECK(warns(both, "several_features"));
    said += warns(both, "several_features");
    const Recognition alone = recognize(prepare_region(one, "one"));
    CHECK(alone.type);
    CHECK(!warns(alone, "several_features"));
  }
  std::printf("\nseveral features: said on %d of %d regions holding two\n", said, pairs);
}

TEST_CASE("a hole's void with stray points in it is still a hole", "[told][robustness]") {
  // a 3 x 2 hole in a 16 x 16 plate, 1,600 to 8,000 points, noise 0.01, 1% to 5% stray points in
  // the plate's bounding box (nearly in its plane: some fall in the void)
  std::mt19937 rng(29);
  int right = 0, cases = 0;
  for (std::size_t n : {1600, 4000, 8000})
    for (double strays : {0.01, 0.05}) {
      Geometry g;
      std::uniform_real_distribution<double> u(-8, 8);
      std::normal_distribution<double> e(0, 0.01);
      while (g.points.size() < n) {
        const double x = u(rng), y = u(rng);
        if (std::pow(x / 3, 2) + std::pow(y / 2, 2) < 1) continue;
        g.points.emplace_back(x, y, e(rng));
      }
      std::uniform_real_distribution<double> z(-0.04, 0.04), w(-8.4, 8.4);
      for (std::size_t i = 0; i < static_cast<std::size_t>(strays * static_cast<double>(n)); ++i)
        g.points.emplace_back(w(rng), w(rng), z(rng));
      INFO(n << " points, " << strays << " stray");
      const Recognition r = recognize(prepare_region(g, "hole"));
      ++cases;
      CHECK(to_string(r.type) == "hole");
      right += to_string(r.type) == "hole";
    }
  std::printf("\nholes with strays in the void: %d of %d\n", right, cases);
}
