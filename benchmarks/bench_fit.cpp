// Fitting speed: recognition (every type of the registry fitted in a region) on bump scans of 1k to 1M points, time per
// type and per stage, objective evaluations, peak memory (each size in a child process of its own) and the growth
// exponent; a 5,000,000-point input read from a file and recognized, with its peak memory per point; and the reverse
// (default) against the paper's forward objective on the same scan: time and accuracy; and the paper's figures beside
// ours. usage: bench_fit [REPORT.md]
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>

#include "ffit/distance/engine.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/parallel.h"
#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/shapes.h"
#include "ffit/templates/step.h"
#include "report.h"
#include "summary.h"

using namespace ffit;
using Clock = std::chrono::steady_clock;

namespace {

BumpTemplate truth() {
  BumpParams p;
  p.pose = Pose::from_axes(Vec3(0.5, -0.3, 0.2), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.5, 0));
  p.height = 1.5, p.radius_u = 3, p.radius_v = 1.8;
  Patch patch;
  patch.length_x = patch.length_y = 16;
  return BumpTemplate(p, patch);
}

// Runs `work` in a child process of its own (so that its peak RSS is its own) and returns the
// text it returned ("" when the child failed).
std::string in_child(const std::function<std::string()>& work) {
  int fd[2];
  if (pipe(fd) != 0) return {};
  const pid_t child = fork();
  if (child == 0) {
    close(fd[0]);
    const std::string text = work();
    if (write(fd[1], text.data(), text.size()) < 0) _exit(1);
    _exit(0);
  }
  close(fd[1]);
  std::string text;
  char buf[512];
  for (ssize_t k; (k = read(fd[0], buf, sizeof buf)) > 0;) text.append(buf, static_cast<std::size_t>(k));
  close(fd[0]);
  int status = 0;
  waitpid(child, &status, 0);
  return text;
}

// One scan of each type recognition fits (10,000 points, noise 0.05 on a 16 x 16 patch), for the
// schedules' comparison: the bump above, a ridge, a hole and a step, each tilted.
std::vector<std::pair<std::string, std::unique_ptr<FeatureTemplate>>> type_scans() {
  Patch patch;
  patch.length_x = patch.length_y = 16;
  const Pose tilted = Pose::from_axes(Vec3(0.5, -0.3, 0.2), Vec3(0.2, 0.1, 1).normalized(), Vec3(1, 0.5, 0));
  std::vector<std::pair<std::string, std::unique_ptr<FeatureTemplate>>> out;
  out.emplace_back("bump", std::make_unique<BumpTemplate>(truth()));
  out.emplace_back("ridge", std::make_unique<RidgeTemplate>(RidgeParams{tilted, 1.2, 2.0}, patch));
  HoleParams h;
  h.pose = tilted, h.radius_u = 2.5, h.radius_v = 1.6;
  out.emplace_back("hole", std::make_unique<HoleTemplate>(h, patch));
  out.emplace_back("step", std::make_unique<StepTemplate>(StepParams{tilted, 1.0, 1.5}, patch));
  return out;
}

// The fit schedules compared: the exhaustive one (the fine stage on every point, every candidate
// measured exactly), the default now, and the default with BFGS started from Gauss-Newton.
std::vector<std::pair<std::string, FitOptions>> schedules() {
  FitOptions before;
  before.fine_stage_points = before.fine_points, before.stop_hopeless = false;
  FitOptions gauss_newton;
  gauss_newton.gauss_newton_start = true;
  return {{"exhaustive", before}, {"now (default)", FitOptions{}}, {"now + Gauss-Newton start", gauss_newton}};
}

// The number after `"key": ` in a JSON text (NaN when absent).
double json_number(const std::string& text, const std::string& key) {
  const std::size_t at = text.rfind("\"" + key + "\": "); // (the last: the top level's, after the candidates)
  return at == std::string::npos ? std::nan("") : std::strtod(text.c_str() + at + key.size() + 4, nullptr);
}

} // namespace

// The types recognition fits, apart by `separator`.
std::string type_list(const char* separator) {
  std::string out;
  for (TemplateType t : region_types()) out += (out.empty() ? "" : separator) + to_string(t);
  return out;
}

int main(int argc, char** argv) {
  // the single-core figures (report.h says so); lifted for the threads table (TBB takes the
  // smallest of the limits alive)
  std::optional<ThreadLimit> one_thread(std::in_place, 1);
  if (argc == 3 && std::string(argv[1]) == "--cold-setup") {
    // (a fresh process, as the CLI is: the set-up's growth below)
    const Geometry scan = read_geometry(argv[2]);
    const auto t0 = Clock::now();
    const Region region = prepare_region(scan, argv[2]);
    std::printf("%.6f\n", std::chrono::duration<double>(Clock::now() - t0).count());
    return 0;
  }
  const std::string report_path = argc > 1 ? argv[1] : "REPORT-fit.md";
  std::ostringstream md;
  md << "# ffit fitting benchmarks\n\n"
     << bench::header() << "\n"
     << "## Recognition (" << type_list(", ") << ") on a bump scan: scaling\n\n"
     << "A tilted bump (h 1.5, radii 3 x 1.8) on a 16 x 16 patch, noise 0.05, sampled by area. Set-up is "
        "`prepare_region` (kd-tree, noise and spacing estimates, isolated points); the fits use at most "
     << FitOptions{}.fine_points
     << " points (a fixed subsample), so their cost levels off and the set-up grows as n log n. "
        "Each size runs in a child process of its own: *peak RSS* is that process's (`getrusage`), the scan included. "
        "Times: median of 3 runs [min, max] (1 run at 1,000,000).\n\n"
     << "| points | set-up (ms) | ";
  for (TemplateType t : region_types()) md << to_string(t) << " (ms, evaluations) | ";
  md << "total (ms) | peak RSS (MB) | bytes per point | recognized |\n|---|---|";
  for (std::size_t k = 0; k < region_types().size(); ++k) md << "---|";
  md << "---|---|---|---|\n";
  const std::size_t types = region_types().size();
  const BumpTemplate bump = truth();
  std::vector<std::pair<double, double>> growth; // (points, total s)
  double total_10k = 0, setup_1m = 0;
  for (std::size_t n : {1000, 10000, 100000, 1000000}) {
    // a child per size: its peak RSS is this size's
    const std::string text = in_child([&] {
      ScanOptions o;
      o.points = n, o.noise = 0.05, o.seed = 5, o.with_normals = false;
      const Geometry scan = sample_template(bump, o, 90);
      const int runs = n >= 1000000 ? 1 : 3;
      std::vector<std::vector<double>> rows; // set-up, each type, total; evaluations
      std::string type;
      std::vector<int> evals;
      for (int r = 0; r < runs; ++r) {
        const auto t0 = Clock::now();
        const Region region = prepare_region(scan);
        const double setup = std::chrono::duration<double>(Clock::now() - t0).count();
        const Recognition rec = recognize(region);
        std::vector<double> row{setup};
        evals.clear();
        for (const FitResult& c : rec.candidates) row.push_back(c.time_s), evals.push_back(c.evaluations);
        row.push_back(setup + rec.time_s);
        rows.push_back(row);
        type = to_string(rec.type);
      }
      rusage ru{};
      getrusage(RUSAGE_SELF, &ru);
      std::ostringstream line;
      for (std::size_t k = 0; k < rows[0].size(); ++k) {
        std::vector<double> v;
        for (const auto& row : rows) v.push_back(row[k]);
        std::sort(v.begin(), v.end());
        line << v[v.size() / 2] << ' ' << v.front() << ' ' << v.back() << ' ';
      }
      for (int e : evals) line << e << ' ';
      line << ru.ru_maxrss << ' ' << type << '\n';
      return line.str();
    });
    std::istringstream in(text);
    std::vector<std::array<double, 3>> m(types + 2);
    std::vector<int> e(types);
    long rss_kb = 0;
    std::string type;
    for (auto& row : m) in >> row[0] >> row[1] >> row[2];
    for (int& x : e) in >> x;
    in >> rss_kb >> type;
    if (!in) {
      md << "| " << n << " | the child failed |\n";
      continue;
    }
    auto cell = [](const double* x) {
      char t[80];
      std::snprintf(t, sizeof t, "%.3g [%.3g, %.3g]", x[0] * 1e3, x[1] * 1e3, x[2] * 1e3);
      return std::string(t);
    };
    md << "| " << n << " | " << cell(m[0].data());
    for (std::size_t k = 0; k < types; ++k) md << " | " << cell(m[k + 1].data()) << " (" << e[k] << ")";
    md << " | " << cell(m[types + 1].data()) << " | " << rss_kb / 1024.0 << " | "
       << std::lround(rss_kb * 1024.0 / static_cast<double>(n)) << " | " << type << " |\n";
    growth.emplace_back(static_cast<double>(n), m[types + 1][0]);
    if (n == 10000) total_10k = m[types + 1][0];
    if (n == 1000000) setup_1m = m[0][0];
    std::cerr << n << " points done\n";
  }
  md << "\nGrowth of the total between sizes (log-log slope; n log n is about 1.1 over a decade, n is 1):";
  for (std::size_t k = 1; k < growth.size(); ++k)
    md << " " << growth[k - 1].first << " to " << growth[k].first << ": "
       << std::log(growth[k].second / growth[k - 1].second) / std::log(growth[k].first / growth[k - 1].first)
       << (k + 1 < growth.size() ? ";" : ".\n");
  bench::summary("recognition of " + std::to_string(types) + " types, 10,000 points, one core", total_10k * 1e3, "ms",
                 50);
  if (growth.size() >= 2) {
    // n log n's log-log slope over the last decade measured
    const auto& [n0, t0] = growth[growth.size() - 2];
    const auto& [n1, t1] = growth.back();
    const double slope = std::log(t1 / t0) / std::log(n1 / n0);
    const double nlogn = 1 + std::log(std::log(n1) / std::log(n0)) / std::log(n1 / n0);
    bench::summary("growth of recognition with the region (log-log slope, " + std::to_string(static_cast<long>(n0)) +
                       " to " + std::to_string(static_cast<long>(n1)) + " points; goal: n log n's)",
                   slope, "", nlogn);
  }

  // 5,000,000 points through the reader, as the CLI takes them: written as a binary PLY file, then
  // read, set up and recognized in a child of its own (read_geometry, prepare_region, recognize)
  {
    const std::size_t n = 5000000;
    const std::string path =
        (std::filesystem::temp_directory_path() / ("ffit-bench-5m-" + std::to_string(getpid()) + ".ply")).string();
    {
      ScanOptions o;
      o.points = n, o.noise = 0.05, o.seed = 7, o.with_normals = false;
      write_ply(path, sample_template(bump, o, 90));
    }
    const double file_mb = static_cast<double>(std::filesystem::file_size(path)) / (1024.0 * 1024.0);
    const std::string text = in_child([&] {
      const auto t0 = Clock::now();
      const Geometry scan = read_geometry(path);
      const auto t1 = Clock::now();
      const Region region = prepare_region(scan, path);
      const auto t2 = Clock::now();
      const Recognition rec = recognize(region);
      const auto t3 = Clock::now();
      rusage ru{};
      getrusage(RUSAGE_SELF, &ru);
      std::ostringstream line;
      const auto s = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
      line << scan.points.size() << ' ' << s(t0, t1) << ' ' << s(t1, t2) << ' ' << s(t2, t3) << ' ' << ru.ru_maxrss
           << ' ' << to_string(rec.type) << '\n';
      return line.str();
    });
    // the set-up's growth: read and set up cold, each in a fresh process (this program
    // again, `--cold-setup FILE`: a forked child would inherit this one's heap, whose free memory
    // spares the smaller input's arrays their faults), three times at 1,000,000 and at 5,000,000
    // points (the median of each: a single run varies by a tenth)
    const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
    const auto cold_setups = [&](const std::string& file) {
      std::vector<double> t;
      for (int r = 0; r < 3; ++r) {
        FILE* pipe = popen(("'" + self + "' --cold-setup '" + file + "'").c_str(), "r");
        if (!pipe) continue;
        double seconds = 0;
        const bool read = std::fscanf(pipe, "%lf", &seconds) == 1;
        if (pclose(pipe) == 0 && read) t.push_back(seconds);
      }
      std::sort(t.begin(), t.end());
      return t;
    };
    const std::vector<double> cold_5m = cold_setups(path);
    std::filesystem::remove(path);
    const std::string path_1m =
        (std::filesystem::temp_directory_path() / ("ffit-bench-1m-" + std::to_string(getpid()) + ".ply")).string();
    {
      ScanOptions o;
      o.points = 1000000, o.noise = 0.05, o.seed = 7, o.with_normals = false;
      write_ply(path_1m, sample_template(bump, o, 90));
    }
    const std::vector<double> cold_1m = cold_setups(path_1m);
    std::filesystem::remove(path_1m);
    std::istringstream in(text);
    std::size_t points = 0;
    double read_s = 0, setup_s = 0, rec_s = 0;
    long rss_kb = 0;
    std::string type;
    in >> points >> read_s >> setup_s >> rec_s >> rss_kb >> type;
    md << "\n## A 5,000,000-point input: read and recognized\n\n"
       << "The bump scan above at 5,000,000 points, written as a binary PLY file (" << std::lround(file_mb)
       << " MB, doubles) and taken as the CLI takes it, in a child process of its own: `read_geometry`, "
          "`prepare_region`, "
          "`recognize` (one run, one thread). Peak RSS is the child's, the whole input included.\n\n"
       << "| points | read (s) | set-up (s) | recognition (s) | total (s) | peak RSS (MB) | bytes per point | "
          "recognized |\n|---|---|---|---|---|---|---|---|\n";
    if (!in || points != n) {
      md << "| " << n << " | the child failed |\n";
    } else {
      const double per_point = rss_kb * 1024.0 / static_cast<double>(n);
      md << "| " << n << " | " << read_s << " | " << setup_s << " | " << rec_s << " | " << read_s + setup_s + rec_s
         << " | " << rss_kb / 1024.0 << " | " << std::lround(per_point) << " | " << type << " |\n\n"
         << "At the default input limit of " << default_max_points
         << " points (`--max-points`, refused above it before "
         << "reading) this is about "
         << std::lround(per_point * static_cast<double>(default_max_points) / 1e9 * 10) / 10.0 << " GB.\n";
      if (cold_1m.size() == 3 && cold_5m.size() == 3) {
        const double ratio = cold_5m[1] / cold_1m[1], slope = std::log(ratio) / std::log(5.0);
        const double nlogn = 1 + std::log(std::log(5e6) / std::log(1e6)) / std::log(5.0);
        md << "\nThe set-up's growth: the same bump at 1,000,000 and 5,000,000 points, each read from a PLY file and "
              "set up "
              "in a fresh process three times (cold, as the CLI sets up), the median [min, max]: "
           << cold_1m[1] << " s [" << cold_1m[0] << ", " << cold_1m[2] << "] and " << cold_5m[1] << " s [" << cold_5m[0]
           << ", " << cold_5m[2] << "], " << ratio << "x (log-log slope " << slope << ", n log n's " << nlogn
           << "). The scaling table's 1,000,000-point set-up (one run, its scan made in the process): " << setup_1m
           << " s.\n";
        bench::summary(
            "growth of the set-up, 1,000,000 to 5,000,000 points, cold, median of 3 (log-log slope; goal: n log n's)",
            slope, "", nlogn);
      }
      // the limit must fit the machines this runs on (24 GiB)
      bench::summary("peak memory per point, a 5,000,000-point input read and recognized (goal: the " +
                         std::to_string(default_max_points / 1000000) + "M-point limit within 24 GiB)",
                     per_point, "bytes", 24.0 * 1024 * 1024 * 1024 / static_cast<double>(default_max_points));
    }
    std::cerr << "5,000,000 points done\n";
  }

  md << "\n## Where recognition's time goes (10,000 points): the stages of each fit\n\n| type | stage | density | "
        "points | robust scale | iterations | evaluations | ms |\n|---|---|---|---|---|---|---|---|\n";
  ScanOptions o;
  o.points = 10000, o.noise = 0.05, o.seed = 5, o.with_normals = false;
  const Region region = prepare_region(sample_template(bump, o, 90));
  for (TemplateType t : region_types()) {
    const FitResult r = fit_template(region, t);
    for (std::size_t i = 0; i < r.stages.size(); ++i) {
      const StageReport& s = r.stages[i];
      md << "| " << to_string(t) << " | " << s.name << " | " << s.density << " | " << s.points << " | "
         << s.robust_scale << " | " << s.iterations << " | " << s.evaluations << " | " << s.time_s * 1e3 << " |\n";
    }
    double staged = 0;
    for (const StageReport& s : r.stages) staged += s.time_s;
    md << "| " << to_string(t) << " | start, exact sigma and M (dense T^I, density " << FitOptions{}.sigma_density
       << ") | | " << region.points.size() << " | | | | " << (r.time_s - staged) * 1e3 << " |\n";
  }

  // the schedules side by side in this run, per scan, type and phase
  md << "\n## Recognition's cost by schedule, type and phase\n\n"
     << "One scan of each type (10,000 points, noise 0.05, a 16 x 16 patch, tilted), recognized with each schedule in "
        "this "
        "process, one thread; ms, the median of 3 runs (evaluations in brackets, the same every run). *exhaustive*: "
        "the fine stage on every point and every candidate measured exactly against its dense T^I (`fine_stage_points "
        "= "
        "fine_points`, `stop_hopeless = false`); *now*: the fine stage on "
     << FitOptions{}.fine_stage_points
     << " points, the final on all, and every candidate but the winner (and the fit a type's choice of base discards) "
        "measured on its own surface "
        "(`stopped_early`). *nulls*: the bases alone (on two threads fitted side by side with the types). What the "
        "schedules' history was is in CHANGELOG.md."
        "\n\n| scan | schedule | recognized | total | nulls |";
  for (TemplateType t : region_types()) md << " " << to_string(t) << " |";
  md << "\n|---|---|---|---|---|";
  for (std::size_t k = 0; k < types; ++k) md << "---|";
  md << "\n";
  std::ostringstream phases_md;
  phases_md
      << "\nWhere each candidate's time went (ms; the median run above): *start* the automatic start, *stages* "
         "the BFGS stages (evaluations coarse / fine / final), *measures* the exact measures against the dense "
         "T^I (or, stopped early, against its own surface), *score* the decision's measure, *errors* the standard "
         "errors; a hole's rim refinement in *refine*.\n\n"
         "| scan | type | schedule | total | start | stages | evaluations | refine | measures | score | errors | "
         "stopped early |\n"
         "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::ostringstream overhead_md;
  overhead_md << "\n### The evaluator's overhead\n\nOne evaluation of the final stage's objective at the fitted "
                 "template of the scan's type (its value and gradient: the distances and Jacobians of the stage's "
                 "points, the type's own term) against the raw geometric work it asks: the template's "
                 "`surface_distances` with Jacobians on the same points and, for a hole's void term, the same for "
                 "T^O: its samples' points, their nearest-point queries on the region's kd-tree, and the points' "
                 "Jacobians for the samples nearer the data than the term's cap (*near*). The two timed in "
                 "alternation, 41 pairs after a warm-up: the medians (us), and the median of the pairs' ratios. "
                 "What the evaluation adds to that is the robust loss (an exponential a point, about 4 us a thousand "
                 "points; Eigen's vectorized exponential took 1.6 times as long here, SSE2 only), the gradient's "
                 "product with the Jacobian, the parameter map and, for the hole, the term's bookkeeping. The last two "
                 "columns compare the evaluation with the queries alone, without T^O's own points and Jacobians (a "
                 "hole's T^O Jacobians, by dual numbers, are about half of what its evaluation adds). The hole's void "
                 "term does not ask again the T^O samples it "
                 "knows to lie beyond its cap (their distance when last asked exceeds the cap by more than they have "
                 "moved since): at a point evaluated again it asks only the near ones again, so the hole has a second "
                 "row, the first evaluation of a fresh objective.\n\n"
                 "| type | points | T^O samples | near | evaluation (us) | raw (us) | overhead | queries alone (us) | "
                 "overhead over them |\n|---|---|---|---|---|---|---|---|---|\n";
  double worst_overhead = 0, now_worst_total = 0;
  for (const auto& [name, shape] : type_scans()) {
    ScanOptions so;
    so.points = 10000, so.noise = 0.05, so.seed = 5, so.with_normals = false;
    const Region reg = prepare_region(sample_template(*shape, so, 90));
    for (const auto& [schedule, fo] : schedules()) {
      RecognizeOptions ro;
      ro.fit = fo;
      std::vector<Recognition> runs;
      for (int r = 0; r < 3; ++r) runs.push_back(recognize(reg, ro));
      std::sort(runs.begin(), runs.end(),
                [](const Recognition& a, const Recognition& b) { return a.time_s < b.time_s; });
      const Recognition& m = runs[1];
      md << "| " << name << " | " << schedule << " | " << to_string(m.type) << " | " << m.time_s * 1e3 << " | "
         << m.nulls_s * 1e3 << " |";
      for (const FitResult& c : m.candidates) md << " " << c.time_s * 1e3 << " (" << c.evaluations << ") |";
      md << "\n";
      if (schedule == "now (default)") now_worst_total = std::max(now_worst_total, m.time_s);
      if (schedule == "now + Gauss-Newton start") continue;
      for (const FitResult& c : m.candidates) {
        std::string evals;
        for (const StageReport& st : c.stages)
          if (st.name != "rim") evals += (evals.empty() ? "" : " / ") + std::to_string(st.evaluations);
        const FitPhases& p = c.phases;
        phases_md << "| " << name << " | " << to_string(c.type) << " | " << schedule << " | " << c.time_s * 1e3 << " | "
                  << p.start * 1e3 << " | " << p.stages * 1e3 << " | " << evals << " | " << p.refine * 1e3 << " | "
                  << p.measures * 1e3 << " | " << p.score * 1e3 << " | " << p.errors * 1e3 << " | "
                  << (c.stopped_early ? "yes" : "") << " |\n";
      }
    }
    // the evaluator against its raw work, at the fitted template of the scan's own type
    const Recognition rec = recognize(reg);
    for (const FitResult& c : rec.candidates) {
      if (to_string(c.type) != name) continue;
      const std::unique_ptr<FeatureTemplate> local =
          transformed(*c.fitted, Mat3::Identity(), -reg.offset / reg.scale, 1 / reg.scale);
      Eigen::VectorXd x0;
      const Objective f = stage_objective(reg, *local, FitOptions{}, 2, x0);
      Eigen::VectorXd g;
      std::vector<Vec3> pts;
      const std::size_t stride = std::max<std::size_t>(1, reg.points.size() / FitOptions{}.fine_points);
      for (std::size_t i = 0; i < reg.points.size(); i += stride) pts.push_back(reg.points[i]);
      const PartLayout outer = local->layout(12).outer; // (the void term's samples: density 12 at most)
      std::vector<Vec3> outer_points;
      local->points(outer.samples, outer_points);
      // the void term's own geometric work besides its queries: its samples' points, and the
      // points and Jacobians of those nearer the data than its cap (hole.cpp's void_full,
      // 3 noise + 2 spacings), as the distances' Jacobians are the reverse term's
      const double cap = 3 * reg.noise + 2 * reg.spacing;
      std::vector<Sample> near;
      for (std::size_t i = 0; i < outer_points.size(); ++i) {
        const double dist = reg.inlier_tree->closest(outer_points[i]).distance;
        if (dist > 0 && dist < cap) near.push_back(outer.samples[i]);
      }
      const std::function<void()> queries = [&] {
        Eigen::VectorXd d;
        Eigen::MatrixXd J;
        local->surface_distances(pts, d, &J);
        for (const Vec3& q : outer_points) reg.inlier_tree->closest(q);
      };
      const std::function<void()> raw = [&] {
        queries();
        if (outer_points.empty()) return;
        std::vector<Vec3> own, near_points;
        Eigen::MatrixXd near_jacobians;
        local->points(outer.samples, own);
        local->points(near, near_points, near_jacobians);
      };
      const auto row = [&](const std::string& label, const std::function<void()>& evaluation,
                           const std::function<void()>& before) {
        const bench::PairTiming pair = bench::measure_pair(raw, evaluation, 41, before);
        const bench::PairTiming alone = bench::measure_pair(queries, evaluation, 41, before);
        overhead_md << "| " << label << " | " << pts.size() << " | " << outer_points.size() << " | " << near.size()
                    << " | " << pair.b.median * 1e6 << " | " << pair.a.median * 1e6 << " | " << pair.ratio << " | "
                    << alone.a.median * 1e6 << " | " << alone.ratio << " |\n";
        worst_overhead = std::max(worst_overhead, pair.ratio);
      };
      row(name, [&] { f(x0, g); }, {});
      if (!outer_points.empty()) {
        // the void term skips the samples it knows to be beyond its cap: at a point evaluated
        // again, all of them; the first evaluation of a fresh objective (made untimed before
        // each pair) asks every sample
        Objective fresh;
        Eigen::VectorXd x1;
        row(
            name + ", the first evaluation (every T^O sample asked)", [&] { fresh(x1, g); },
            [&] { fresh = stage_objective(reg, *local, FitOptions{}, 2, x1); });
      }
    }
    std::cerr << "schedules on the " << name << " scan done\n";
  }
  md << phases_md.str() << overhead_md.str();
  bench::summary("recognition of " + std::to_string(types) +
                     " types on a scan of each, 10,000 points, one core (the slowest scan)",
                 now_worst_total * 1e3, "ms", 50);
  bench::summary(
      "evaluator overhead (an evaluation of the final stage against its raw distances and queries, worst type)",
      worst_overhead, "", 1.3);

  // the whole process as a user runs it: an 8,000-point XYZ file recognized by the CLI
  {
    const std::filesystem::path cli =
        std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "bin" / "ffit";
    const std::string dir =
        (std::filesystem::temp_directory_path() / ("ffit-bench-cli-" + std::to_string(getpid()))).string();
    std::filesystem::create_directories(dir);
    ScanOptions so;
    so.points = 8000, so.noise = 0.05, so.seed = 9, so.with_normals = false;
    write_xyz(dir + "/bump.xyz", sample_template(bump, so, 90));
    md << "\n## The whole process: `ffit recognize` on an 8,000-point XYZ file\n\n"
       << "The bump scan above at 8,000 points written as XYZ text, recognized by the CLI (`" << cli.filename().string()
       << " recognize bump.xyz --json out.json --threads N`), from its start to its exit (fork, exec, wait), the "
          "median of 5 "
          "runs [min, max], ms; its parts from the report (`read_time_s`, `region_time_s`, `time_s`), the rest is the "
          "process's start, the report's writing and the exit.\n\n"
       << "| threads | whole process | read | region | recognition | the rest | recognized "
          "|\n|---|---|---|---|---|---|---|\n";
    if (!std::filesystem::exists(cli)) md << "| | the CLI is not built beside this benchmark |\n";
    for (int threads : {1, 2}) {
      if (!std::filesystem::exists(cli)) break;
      std::vector<std::array<double, 4>> runs;
      std::string type;
      for (int r = 0; r < 5; ++r) {
        const std::string out = dir + "/out.json", threads_text = std::to_string(threads);
        const auto t0 = Clock::now();
        const pid_t child = fork();
        if (child == 0) {
          const int null = open("/dev/null", O_WRONLY);
          dup2(null, 1), dup2(null, 2);
          execl(cli.c_str(), "ffit", "recognize", (dir + "/bump.xyz").c_str(), "--json", out.c_str(), "--threads",
                threads_text.c_str(), nullptr);
          _exit(127);
        }
        int status = 0;
        waitpid(child, &status, 0);
        const double whole = std::chrono::duration<double>(Clock::now() - t0).count();
        std::ifstream in(out);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        const std::size_t at = text.rfind("\"type\": \"");
        if (at != std::string::npos) type = text.substr(at + 9, text.find('"', at + 9) - at - 9);
        runs.push_back(
            {whole, json_number(text, "read_time_s"), json_number(text, "region_time_s"), json_number(text, "time_s")});
      }
      std::sort(runs.begin(), runs.end(), [](const auto& a, const auto& b) { return a[0] < b[0]; });
      const auto& m = runs[2];
      char row[240];
      std::snprintf(row, sizeof row, "| %d | %.1f [%.1f, %.1f] | %.1f | %.1f | %.1f | %.1f | %s |\n", threads,
                    m[0] * 1e3, runs.front()[0] * 1e3, runs.back()[0] * 1e3, m[1] * 1e3, m[2] * 1e3, m[3] * 1e3,
                    (m[0] - m[1] - m[2] - m[3]) * 1e3, type.c_str());
      md << row;
      if (threads == 2)
        bench::summary("`ffit recognize` on an 8,000-point XYZ file, the whole process, 2 threads", m[0] * 1e3, "ms",
                       100);
    }
    std::filesystem::remove_all(dir);
    std::cerr << "the whole process done\n";
  }

  // the two distance engines side by side, the same scans, the same process
  md << "\n## Engines: recognition on CGAL's and on Embree's distance fields\n\n"
     << "The region's fields (its points, its inliers) and the dense `T^I` of each fit's measures on each engine "
        "(`--engine cgal|embree`; the neighbour statistics of the set-up are CGAL's kd-tree on both). One thread, "
        "median of "
        "3 runs [min, max], ms; the answers are the same (tests/test_engines.cpp).\n\n";
  if (!engine_available(Engine::embree)) {
    md << "Embree is not built here (libembree-dev not installed): CGAL alone.\n\n";
  }
  md << "| points | engine | set-up | recognition | type | embree / cgal (recognition) |\n|---|---|---|---|---|---|\n";
  for (std::size_t n : {10000, 100000}) {
    ScanOptions so;
    so.points = n, so.noise = 0.05, so.seed = 5, so.with_normals = false;
    const Geometry scan = sample_template(bump, so, 90);
    double cgal_rec = 0;
    for (Engine engine : {Engine::cgal, Engine::embree}) {
      if (!engine_available(engine)) continue;
      std::vector<double> setup, rec;
      std::string type;
      for (int r = 0; r < 3; ++r) {
        const auto t0 = Clock::now();
        const Region reg = prepare_region(scan, "scan", engine);
        const auto t1 = Clock::now();
        RecognizeOptions ro;
        ro.fit.engine = engine;
        type = to_string(recognize(reg, ro).type);
        setup.push_back(std::chrono::duration<double>(t1 - t0).count());
        rec.push_back(std::chrono::duration<double>(Clock::now() - t1).count());
      }
      std::sort(setup.begin(), setup.end());
      std::sort(rec.begin(), rec.end());
      char c[200];
      std::snprintf(c, sizeof c, "| %zu | %s | %.3g [%.3g, %.3g] | %.3g [%.3g, %.3g] | %s | ", n,
                    to_string(engine).c_str(), setup[1] * 1e3, setup[0] * 1e3, setup[2] * 1e3, rec[1] * 1e3,
                    rec[0] * 1e3, rec[2] * 1e3, type.c_str());
      md << c;
      if (engine == Engine::cgal)
        cgal_rec = rec[1], md << " |\n";
      else
        md << rec[1] / cgal_rec << " |\n";
    }
    std::cerr << "engines " << n << " done\n";
  }

  // 1 against 2 threads: the parallel loops are the set-up's neighbour pass, the reverse term's
  // distances and Jacobians, and the final distances to the dense template
  md << "\n## Threads: recognition on 1 and 2 threads\n\n"
     << "The same scans, with `ThreadLimit(1)` and `ThreadLimit(2)` (the rest of this report runs on one thread). "
        "Median of 3 "
        "runs [min, max], ms. The answers are the same on any number of threads (the loops write by index and reduce "
        "in "
        "order; the CLI test checks the JSON byte for byte).\n\n"
     << "| points | set-up, 1 thread | set-up, 2 threads | recognition, 1 thread | recognition, 2 threads | total "
        "speed-up |\n|---|---|---|---|---|---|\n";
  for (std::size_t n : {10000, 100000}) {
    ScanOptions so;
    so.points = n, so.noise = 0.05, so.seed = 5, so.with_normals = false;
    const Geometry scan = sample_template(bump, so, 90);
    double med[2][2], lo[2][2], hi[2][2];
    one_thread.reset();
    for (int threads = 1; threads <= 2; ++threads) {
      const ThreadLimit limit(threads);
      std::vector<double> setup, rec;
      for (int r = 0; r < 3; ++r) {
        const auto t0 = Clock::now();
        const Region reg = prepare_region(scan);
        const auto t1 = Clock::now();
        recognize(reg);
        setup.push_back(std::chrono::duration<double>(t1 - t0).count());
        rec.push_back(std::chrono::duration<double>(Clock::now() - t1).count());
      }
      std::sort(setup.begin(), setup.end());
      std::sort(rec.begin(), rec.end());
      med[threads - 1][0] = setup[1], lo[threads - 1][0] = setup[0], hi[threads - 1][0] = setup[2];
      med[threads - 1][1] = rec[1], lo[threads - 1][1] = rec[0], hi[threads - 1][1] = rec[2];
    }
    auto cell = [&](int t, int k) {
      char c[80];
      std::snprintf(c, sizeof c, "%.3g [%.3g, %.3g]", med[t][k] * 1e3, lo[t][k] * 1e3, hi[t][k] * 1e3);
      return std::string(c);
    };
    md << "| " << n << " | " << cell(0, 0) << " | " << cell(1, 0) << " | " << cell(0, 1) << " | " << cell(1, 1) << " | "
       << (med[0][0] + med[0][1]) / (med[1][0] + med[1][1]) << " |\n";
    std::cerr << "threads " << n << " done\n";
  }
  one_thread.emplace(1);

  md << "\n## Reverse (default) against the paper's forward objective, same scan\n\n"
     << "| objective | height | radius_u | radius_v | worst error | ms | evaluations "
        "|\n|---|---|---|---|---|---|---|\n";
  for (Direction d : {Direction::reverse, Direction::forward}) {
    FitOptions fo;
    fo.direction = d;
    const FitResult r = fit_template(region, TemplateType::bump, fo);
    const auto& p = dynamic_cast<const BumpTemplate&>(*r.fitted).params;
    const double e =
        std::max({std::abs(p.height / 1.5 - 1), std::abs(p.radius_u / 3 - 1), std::abs(p.radius_v / 1.8 - 1)});
    md << "| " << to_string(d) << " | " << p.height << " | " << p.radius_u << " | " << p.radius_v << " | " << 100 * e
       << "% | " << r.time_s * 1e3 << " | " << r.evaluations << " |\n";
  }
  md << "\n## Against the paper\n\n"
     << "The paper's figures (a 1.2 GHz Pentium III) beside ours on equivalent work, on the machine above, one core. "
        "Theirs: recognition with a 5 x 5 template, scan size not stated; 57 extendable steps. Ours: recognition of "
        "the "
     << types << " types (" << type_list(", ")
     << ") at 10,000 points (coarse 5 x 5 stage, then dense); the 80-step tube of 30,000 points is in the "
        "extendable section of this report.\n\n"
     << "| work | paper | ffit | ratio |\n|---|---|---|---|\n"
     << "| recognition (" << types << " types) | < 60 s | " << total_10k * 1e3 << " ms | " << 60 / total_10k
     << " x faster |\n";
  std::ofstream(report_path) << md.str();
  std::cout << md.str();
  return 0;
}
