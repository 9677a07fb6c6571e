// Extendable templates: an 80-step tube of 30,000 points (time per step and in total, linear
// against bspline, warm-started BFGS or not), the figure-eight tube through its crossing (per-step
// time and objective, plotted), and a curved ridge (its start against its steps).
// usage: bench_extend [REPORT.md [PLOT-DIRECTORY]]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "ffit/distance/engine.h"
#include "ffit/extend/plot.h"
#include "ffit/extend/track.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "ffit/templates/shapes.h"
#include "report.h"
#include "summary.h"

using namespace ffit;

namespace {

PointSetDistance tube_scan(const std::vector<Vec3>& c, bool closed, std::size_t points, unsigned seed) {
  ScanOptions o;
  o.points = points, o.noise = 0.01, o.seed = seed, o.with_normals = false;
  return PointSetDistance(sample_surface(sweep_circle(c, std::vector<double>(c.size(), 1.0), closed, 48), o).points);
}

struct Summary {
  std::size_t steps = 0;
  double total_ms = 0, step_median_ms = 0, step_q1_ms = 0, step_q3_ms = 0, first_ms = 0, iterations = 0, prediction = 0;
  std::string stopped;
};

using Tracker = Track (*)(const PointSetDistance&, const Vec3&, const TrackOptions&, const std::string&);

// The run of median total time over `repeats` runs.
Track median_run(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, int repeats, Tracker tracker) {
  std::vector<std::pair<double, Track>> runs;
  for (int k = 0; k < repeats; ++k) {
    Track t = tracker(data, start, o, "bench");
    runs.emplace_back(t.time_s, std::move(t));
  }
  std::sort(runs.begin(), runs.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  return std::move(runs[runs.size() / 2].second);
}

// The median over `repeats` runs of the total time; per-step figures from the median run.
Summary run(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, int repeats, Tracker tracker) {
  const Track t = median_run(data, start, o, repeats, tracker);
  Summary s;
  s.steps = t.steps.size();
  s.total_ms = 1e3 * t.time_s;
  std::vector<double> ms;
  for (const TrackStep& step : t.steps) {
    if (step.iterations == 0 && step.prediction_error == 0) { // the start instance: its fit is the start's
      s.first_ms = 1e3 * step.time_s;
      continue;
    }
    ms.push_back(1e3 * step.time_s);
    s.iterations += step.iterations;
    s.prediction += step.prediction_error;
  }
  s.iterations /= static_cast<double>(std::max<std::size_t>(ms.size(), 1));
  s.prediction /= static_cast<double>(std::max<std::size_t>(ms.size(), 1));
  s.step_median_ms = median(ms);
  s.step_q1_ms = quantile(ms, 0.25);
  s.step_q3_ms = quantile(ms, 0.75);
  s.stopped =
      to_string(t.stopped_because) + (t.stopped_back == TrackStop::none ? "" : " / " + to_string(t.stopped_back));
  return s;
}

std::string row(const std::string& name, const Summary& s) {
  char text[400];
  std::snprintf(text, sizeof text, "| %s | %zu | %.1f | %.3f (%.3f-%.3f) | %.1f | %.1f | %.4f | %s |\n", name.c_str(),
                s.steps, s.total_ms, s.step_median_ms, s.step_q1_ms, s.step_q3_ms, s.first_ms, s.iterations,
                s.prediction, s.stopped.c_str());
  return text;
}

const char* table_head =
    "| run | steps | total (ms) | per step, median (IQR) (ms) | start (ms) | iterations a step | prediction off (r) | "
    "stopped |\n"
    "|---|---|---|---|---|---|---|---|\n";

double arc_ridge(double x, double y) {
  const double t = std::abs(std::hypot(x, y) - 10);
  return t < 1 ? 0.5 * std::pow(1 - t * t, 3) : 0.0;
}

} // namespace

int main(int argc, char** argv) {
  const ThreadLimit one_thread(1); // the single-core figures (report.h says so)
  const std::string report_path = argc > 1 ? argv[1] : "REPORT-extend.md";
  const std::string plot_dir = argc > 2 ? argv[2] : ".";
  const int repeats = 5;
  std::ostringstream md;
  md << "# ffit extendable-template benchmarks\n\n"
     << bench::header() << "- each figure: the median of " << repeats
     << " runs (per-step figures from the median run)\n\n";

  // 1. the 80-step tube
  const std::vector<Vec3> helix = helix_centerline(5, 6, 2, 800);
  const PointSetDistance tube = tube_scan(helix, false, 30000, 11);
  const Vec3 start = helix[400] + any_perpendicular((helix[401] - helix[399]).normalized());
  md << "## An 80-step tube of 30,000 points\n\n"
     << "A helix tube (radius 1, helix radius 5, pitch 6, two turns: 64 radii long), 30,000 points, noise 0.01; "
        "tracked both "
        "ways from a point on its wall half way along; step 0.8 r. \"Start\" is the first instance (growing balls, "
        "three "
        "cylinder fits each, the noise estimate); the steps are the refits.\n\n"
     << table_head;
  Summary headline;
  for (Estimator e : {Estimator::bspline, Estimator::linear})
    for (bool warm : {true, false}) {
      TrackOptions o;
      o.estimator = e;
      o.warm_start = warm;
      const Summary s = run(tube, start, o, repeats, track_tube);
      if (e == Estimator::bspline && warm) headline = s;
      md << row(to_string(e) + (warm ? "" : ", cold BFGS"), s);
      std::cerr << "tube " << to_string(e) << (warm ? " warm" : " cold") << " done\n";
    }
  // what following branches costs a tube that has none (the search beside every step and beyond
  // both ends finds nothing here)
  Summary single;
  {
    TrackOptions o;
    o.branches = false;
    single = run(tube, start, o, repeats, track_tube);
    md << row("bspline, branches not followed", single);
  }
  {
    char text[300];
    std::snprintf(
        text, sizeof text,
        "\nFollowing branches (the default) costs this tube %.1f ms against %.1f ms with `--no-branches` (x%.2f): "
        "the search for walls no step explains beside every step and beyond both ends.\n",
        headline.total_ms, single.total_ms, headline.total_ms / single.total_ms);
    md << text;
  }

  // 2. the figure eight through its crossing
  const std::vector<Vec3> eight = figure_eight_centerline(10, 0.5, 1200);
  const PointSetDistance crossing = tube_scan(eight, true, 40000, 12);
  const Vec3 eight_start = eight[300] + Vec3(1, 0, 0);
  md << "\n## A figure-eight tube through its crossing\n\n"
     << "The lobes pass 0.5 r apart at the crossing (the two walls interpenetrate there); 40,000 points, noise 0.01, "
        "closed "
        "path of 96 radii.\n\n"
     << table_head;
  for (Estimator e : {Estimator::bspline, Estimator::linear}) {
    TrackOptions o;
    o.estimator = e;
    md << row(to_string(e), run(crossing, eight_start, o, repeats, track_tube));
  }
  {
    const Track t = track_tube(crossing, eight_start, {});
    const std::string plot = plot_dir + "/extend-figure-eight.svg";
    std::ofstream(plot) << steps_svg(t, "figure-eight tube, bspline");
    // the steps within 2 radii of the crossing (the origin) against the rest
    std::vector<double> near_obj, far_obj, near_ms, far_ms;
    for (const TrackStep& s : t.steps) {
      const bool near = s.center.norm() < 2;
      (near ? near_obj : far_obj).push_back(s.objective);
      if (s.iterations > 0) (near ? near_ms : far_ms).push_back(1e3 * s.time_s);
    }
    char text[400];
    std::snprintf(text, sizeof text,
                  "\nAt the crossing (the %zu steps within 2 r of it) the median objective is %.4f against %.4f "
                  "elsewhere, the median "
                  "step time %.3f ms against %.3f ms: the paper's Figure 7b spike. Plot: `extend-figure-eight.svg`.\n",
                  near_obj.size(), median(near_obj), median(far_obj), median(near_ms), median(far_ms));
    md << text;
  }

  // 3. an elliptic tube and a tree
  {
    md << "\n## An elliptic tube and a tree\n\n"
       << "The helix above with an elliptic section (semi-axes 1 and 0.5, the major axis turning 0.05 rad per unit of "
          "path), "
          "30,000 points, noise 0.01: each step fits the ellipse (a direct least-squares ellipse fit about the "
          "predicted axis, "
          "then BFGS on both semi-axes). A Y (a trunk of radius 1, 12 long, dividing at 90 degrees into branches of "
          "0.8 and "
          "0.55 radii bending away, 14 radii long each; 25,000 points, noise 1% of the smallest radius) tracked from a "
          "start on the trunk: the trunk alone (`--no-branches`), then the whole tree (each branch's start, growing "
          "balls, "
          "and its second pass from its far end included).\n\n"
       << table_head;
    const std::vector<double> a(helix.size(), 1.0), b(helix.size(), 0.5);
    std::vector<double> angle(helix.size(), 0.0);
    for (std::size_t i = 1; i < helix.size(); ++i) angle[i] = angle[i - 1] + 0.05 * (helix[i] - helix[i - 1]).norm();
    ScanOptions eo;
    eo.points = 30000, eo.noise = 0.01, eo.seed = 13, eo.with_normals = false;
    const PointSetDistance elliptic(sample_surface(sweep_ellipse(helix, a, b, angle, false, 64), eo).points);
    const std::vector<CurveFrame> frames = rotation_minimizing_frames(helix, false);
    const Vec3 e_start = helix[400] + frames[400].normal; // on the wall at the end of the major axis
    md << row("elliptic tube, bspline", run(elliptic, e_start, TrackOptions{}, repeats, track_tube));
    md << row("round tube above, bspline", headline);
    std::cerr << "elliptic tube done\n";
    // the Y
    const auto limb = [](const Vec3& from, const Vec3& d, double length, double bend) {
      std::vector<Vec3> c;
      Vec3 p = from, t = d.normalized();
      for (int i = 0; i <= 200; ++i, p += length / 200 * t) {
        c.push_back(p);
        t = Eigen::AngleAxisd(bend / 200, Vec3::UnitY()) * t;
      }
      return c;
    };
    const double h = M_PI / 4;
    const std::vector<TreeTube> y_tubes{
        {limb(Vec3(0, 0, -12), Vec3::UnitZ(), 12, 0), 1.0},
        {limb(Vec3::Zero(), Vec3(std::sin(h), 0, std::cos(h)), 14 * 0.8, 0.3), 0.8},
        {limb(Vec3::Zero(), Vec3(-std::sin(h), 0, std::cos(h)), 14 * 0.55, -0.3), 0.55}};
    ScanOptions yo;
    yo.points = 25000, yo.noise = 0.0055, yo.seed = 17, yo.with_normals = false;
    const PointSetDistance y_data(sample_tube_tree(y_tubes, yo).points);
    const Vec3 y_start(1, 0, -8);
    for (const bool branches : {false, true}) {
      TrackOptions o;
      o.branches = branches;
      const Track t = median_run(y_data, y_start, o, repeats, track_tube);
      std::size_t steps = t.steps.size();
      if (!t.branches.empty()) {
        steps = 0;
        for (const TrackBranch& br : t.branches) steps += br.steps.size();
      }
      char text[300];
      std::snprintf(
          text, sizeof text,
          "| Y, %s | %zu (%zu branches, %zu junctions) | %.1f | %.3f a step, the starts included | | | | %s |\n",
          branches ? "the whole tree" : "the trunk alone", steps, std::max<std::size_t>(1, t.branches.size()),
          t.junctions.size(), 1e3 * t.time_s, 1e3 * t.time_s / static_cast<double>(steps),
          (to_string(t.stopped_because) + " / " + to_string(t.stopped_back)).c_str());
      md << text;
    }
    std::cerr << "tree done\n";
  }

  // 4. a curved ridge
  ScanOptions so;
  so.points = 30000, so.noise = 0.01, so.seed = 31, so.with_normals = false;
  const PointSetDistance ridge(sample_surface(height_field(arc_ridge, -9, 9, 2, 12, 361, 201), so).points);
  md << "\n## A curved ridge\n\n"
     << "h 0.5, w 1 along an arc of radius 10 across an 18 x 10 height field, 30,000 points, noise 0.01; step 0.8 w. "
        "The start "
        "is Algorithm 1's ridge-versus-plane test on growing balls. (Prediction error in units of w.)\n\n"
     << table_head;
  for (Estimator e : {Estimator::bspline, Estimator::linear}) {
    TrackOptions o;
    o.estimator = e;
    md << row(to_string(e), run(ridge, Vec3(0.3, 10, 0.5), o, repeats, track_ridge));
  }

  // the two engines side by side: the ridge's start is Algorithm 1 on balls (the region's fields
  // and the measures on the engine); the steps' local regions are kd-tree range searches and the
  // refits the instances' own distances, the same on either
  md << "\n## Engines: the curved ridge tracked with CGAL's and Embree's fields\n\n";
  if (!engine_available(Engine::embree))
    md << "Embree is not built here (libembree-dev not installed): CGAL alone.\n\n";
  md << table_head;
  for (Engine engine : {Engine::cgal, Engine::embree}) {
    if (!engine_available(engine)) continue;
    TrackOptions o;
    o.engine = engine;
    md << row("bspline, " + to_string(engine), run(ridge, Vec3(0.3, 10, 0.5), o, repeats, track_ridge));
  }

  char text[600];
  std::snprintf(text, sizeof text,
                "\n## Against the paper\n\n| | steps | total | per step |\n|---|---|---|---|\n"
                "| the paper (1.2 GHz Pentium III) | 57 | 2 h | about 126 s |\n"
                "| ffit, the 80-step tube above (one core) | %zu | %.1f ms | %.3f ms (median) |\n\n"
                "The target was about a second for 80 steps; the whole track, start included, takes %.1f ms.\n",
                headline.steps, headline.total_ms, headline.step_median_ms, headline.total_ms);
  md << text;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  md << "\nPeak RSS of this whole program (every scan above held at once): " << ru.ru_maxrss / 1024.0 << " MB.\n";
  bench::summary("80-step tube, 30,000 points, one core (whole track)", headline.total_ms, "ms", 1000);
  std::ofstream(report_path) << md.str();
  std::cout << md.str();
  return 0;
}
