// Fitting speed: recognition (every type of the registry fitted in a region) on bump scans of 1k to 1M points, time per type
// and per stage, objective evaluations, peak memory (each size in a child process of its own) and
// the growth exponent; a 5,000,000-point input read from a file and recognized, with its peak
// memory per point; and the reverse (default) against the paper's forward objective on the
// same scan: time and accuracy; and the paper's figures beside ours.
// usage: bench_fit [REPORT.md]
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
#include "ffit/templates/shapes.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/parallel.h"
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
  const std::string report_path = argc > 1 ? argv[1] : "REPORT-fit.md";
  std::ostringstream md;
  md << "# ffit fitting benchmarks\n\n" << bench::header() << "\n"
     << "## Recognition (" << type_list(", ") << ") on a bump scan: scaling\n\n"
     << "A tilted bump (h 1.5, radii 3 x 1.8) on a 16 x 16 patch, noise 0.05, sampled by area. Set-up is "
        "`prepare_region` (kd-tree, noise and spacing estimates, isolated points); the fits use at most "
     << FitOptions{}.fine_points << " points (a fixed subsample), so their cost levels off and the set-up grows as n log n. "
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
  double total_10k = 0;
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
    md << " | " << cell(m[types + 1].data()) << " | " << rss_kb / 1024.0 << " | " << std::lround(rss_kb * 1024.0 / static_cast<double>(n)) << " | " << type << " |\n";
    growth.emplace_back(static_cast<double>(n), m[types + 1][0]);
    if (n == 10000) total_10k = m[types + 1][0];
    std::cerr << n << " points done\n";
  }
  md << "\nGrowth of the total between sizes (log-log slope; n log n is about 1.1 over a decade, n is 1):";
  for (std::size_t k = 1; k < growth.size(); ++k)
    md << " " << growth[k - 1].first << " to " << growth[k].first << ": "
       << std::log(growth[k].second / growth[k - 1].second) / std::log(growth[k].first / growth[k - 1].first) << (k + 1 < growth.size() ? ";" : ".\n");
  bench::summary("recognition of " + std::to_string(types) + " types, 10,000 points, one core", total_10k * 1e3, "ms", 50);
  if (growth.size() >= 2) {
    // n log n's log-log slope over the last decade measured
    const auto& [n0, t0] = growth[growth.size() - 2];
    const auto& [n1, t1] = growth.back();
    const double slope = std::log(t1 / t0) / std::log(n1 / n0);
    const double nlogn = 1 + std::log(std::log(n1) / std::log(n0)) / std::log(n1 / n0);
    bench::summary("growth of recognition with the region (log-log slope, " + std::to_string(static_cast<long>(n0)) + " to " +
                   std::to_string(static_cast<long>(n1)) + " points; goal: n log n's)", slope, "", nlogn);
  }

  // 5,000,000 points through the reader, as the CLI takes them: written as a binary PLY file, then
  // read, set up and recognized in a child of its own (read_geometry, prepare_region, recognize)
  {
    const std::size_t n = 5000000;
    const std::string path = (std::filesystem::temp_directory_path() / ("ffit-bench-5m-" + std::to_string(getpid()) + ".ply")).string();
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
      line << scan.points.size() << ' ' << s(t0, t1) << ' ' << s(t1, t2) << ' ' << s(t2, t3) << ' ' << ru.ru_maxrss << ' ' << to_string(rec.type) << '\n';
      return line.str();
    });
    std::filesystem::remove(path);
    std::istringstream in(text);
    std::size_t points = 0;
    double read_s = 0, setup_s = 0, rec_s = 0;
    long rss_kb = 0;
    std::string type;
    in >> points >> read_s >> setup_s >> rec_s >> rss_kb >> type;
    md << "\n## A 5,000,000-point input: read and recognized\n\n"
       << "The bump scan above at 5,000,000 points, written as a binary PLY file (" << std::lround(file_mb)
       << " MB, doubles) and taken as the CLI takes it, in a child process of its own: `read_geometry`, `prepare_region`, "
          "`recognize` (one run, one thread). Peak RSS is the child's, the whole input included.\n\n"
       << "| points | read (s) | set-up (s) | recognition (s) | total (s) | peak RSS (MB) | bytes per point | recognized |\n|---|---|---|---|---|---|---|---|\n";
    if (!in || points != n) {
      md << "| " << n << " | the child failed |\n";
    } else {
      const double per_point = rss_kb * 1024.0 / static_cast<double>(n);
      md << "| " << n << " | " << read_s << " | " << setup_s << " | " << rec_s << " | " << read_s + setup_s + rec_s << " | "
         << rss_kb / 1024.0 << " | " << std::lround(per_point) << " | " << type << " |\n\n"
         << "At the default input limit of " << default_max_points << " points (`--max-points`, refused above it before "
         << "reading) this is about " << std::lround(per_point * static_cast<double>(default_max_points) / 1e9 * 10) / 10.0
         << " GB.\n";
      // the limit must fit the machines this runs on (24 GiB)
      bench::summary("peak memory per point, a 5,000,000-point input read and recognized (goal: the " +
                         std::to_string(default_max_points / 1000000) + "M-point limit within 24 GiB)",
                     per_point, "bytes", 24.0 * 1024 * 1024 * 1024 / static_cast<double>(default_max_points));
    }
    std::cerr << "5,000,000 points done\n";
  }

  md << "\n## Where recognition's time goes (10,000 points): the stages of each fit\n\n| type | stage | density | points | robust scale | iterations | evaluations | ms |\n|---|---|---|---|---|---|---|---|\n";
  ScanOptions o;
  o.points = 10000, o.noise = 0.05, o.seed = 5, o.with_normals = false;
  const Region region = prepare_region(sample_template(bump, o, 90));
  for (TemplateType t : region_types()) {
    const FitResult r = fit_template(region, t);
    for (std::size_t i = 0; i < r.stages.size(); ++i) {
      const StageReport& s = r.stages[i];
      md << "| " << to_string(t) << " | " << s.name << " | " << s.density << " | " << s.points << " | " << s.robust_scale << " | " << s.iterations << " | "
         << s.evaluations << " | " << s.time_s * 1e3 << " |\n";
    }
    double staged = 0;
    for (const StageReport& s : r.stages) staged += s.time_s;
    md << "| " << to_string(t) << " | start, exact sigma and M (dense T^I, density " << FitOptions{}.sigma_density << ") | | "
       << region.points.size() << " | | | | " << (r.time_s - staged) * 1e3 << " |\n";
  }

  // the two distance engines side by side, the same scans, the same process
  md << "\n## Engines: recognition on CGAL's and on Embree's distance fields\n\n"
     << "The region's fields (its points, its inliers) and the dense `T^I` of each fit's measures on each engine "
        "(`--engine cgal|embree`; the neighbour statistics of the set-up are CGAL's kd-tree on both). One thread, median of "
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
      std::snprintf(c, sizeof c, "| %zu | %s | %.3g [%.3g, %.3g] | %.3g [%.3g, %.3g] | %s | ", n, to_string(engine).c_str(), setup[1] * 1e3,
                    setup[0] * 1e3, setup[2] * 1e3, rec[1] * 1e3, rec[0] * 1e3, rec[2] * 1e3, type.c_str());
      md << c;
      if (engine == Engine::cgal) cgal_rec = rec[1], md << " |\n";
      else md << rec[1] / cgal_rec << " |\n";
    }
    std::cerr << "engines " << n << " done\n";
  }

  // 1 against 2 threads: the parallel loops are the set-up's neighbour pass, the reverse term's
  // distances and Jacobians, and the final distances to the dense template
  md << "\n## Threads: recognition on 1 and 2 threads\n\n"
     << "The same scans, with `ThreadLimit(1)` and `ThreadLimit(2)` (the rest of this report runs on one thread). Median of 3 "
        "runs [min, max], ms. The answers are the same on any number of threads (the loops write by index and reduce in "
        "order; the CLI test checks the JSON byte for byte).\n\n"
     << "| points | set-up, 1 thread | set-up, 2 threads | recognition, 1 thread | recognition, 2 threads | total speed-up |\n|---|---|---|---|---|---|\n";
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
     << "| objective | height | radius_u | radius_v | worst error | ms | evaluations |\n|---|---|---|---|---|---|---|\n";
  for (Direction d : {Direction::reverse, Direction::forward}) {
    FitOptions fo;
    fo.direction = d;
    const FitResult r = fit_template(region, TemplateType::bump, fo);
    const auto& p = dynamic_cast<const BumpTemplate&>(*r.fitted).params;
    const double e = std::max({std::abs(p.height / 1.5 - 1), std::abs(p.radius_u / 3 - 1), std::abs(p.radius_v / 1.8 - 1)});
    md << "| " << to_string(d) << " | " << p.height << " | " << p.radius_u << " | " << p.radius_v << " | " << 100 * e << "% | "
       << r.time_s * 1e3 << " | " << r.evaluations << " |\n";
  }
  md << "\n## Against the paper\n\n"
     << "The paper's figures (a 1.2 GHz Pentium III) beside ours on equivalent work, on the machine above, one core. "
        "Theirs: recognition with a 5 x 5 template, scan size not stated; 57 extendable steps. Ours: recognition of the "
     << types << " types (" << type_list(", ") << ") at 10,000 points (coarse 5 x 5 stage, then dense); the 80-step tube of 30,000 points is in the "
        "extendable section of this report.\n\n"
     << "| work | paper | ffit | ratio |\n|---|---|---|---|\n"
     << "| recognition (" << types << " types) | < 60 s | " << total_10k * 1e3 << " ms | " << 60 / total_10k << " x faster |\n";
  std::ofstream(report_path) << md.str();
  std::cout << md.str();
  return 0;
}
