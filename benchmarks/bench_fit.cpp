// Fitting speed: recognition (bump, ridge, hole) on bump scans of growing size, time per type
// and per stage, objective evaluations; and the reverse (default) against the paper's forward
// objective on the same scan: time and accuracy.
// usage: bench_fit [REPORT.md]
#include <chrono>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>

#include "ffit/fitting/fit.h"
#include "ffit/templates/shapes.h"
#include "report.h"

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

} // namespace

int main(int argc, char** argv) {
  const std::string report_path = argc > 1 ? argv[1] : "REPORT-fit.md";
  std::ostringstream md;
  md << "# ffit fitting benchmarks\n\n" << bench::header() << "\n"
     << "## Recognition (bump, ridge, hole) on a bump scan\n\n"
     << "A tilted bump (h 1.5, radii 3 x 1.8) on a 16 x 16 patch, noise 0.05, sampled by area. The fits use at most "
     << FitOptions{}.fine_points << " points (a fixed subsample); set-up includes the kd-tree, noise and spacing estimates.\n\n"
     << "| points | set-up (ms) | bump (ms, evaluations) | ridge (ms, evaluations) | hole (ms, evaluations) | total (ms) | recognized |\n"
     << "|---|---|---|---|---|---|---|\n";
  const BumpTemplate bump = truth();
  for (std::size_t n : {1000, 10000, 100000}) {
    ScanOptions o;
    o.points = n, o.noise = 0.05, o.seed = 5, o.with_normals = false;
    const Geometry scan = sample_template(bump, o, 90);
    const auto t0 = Clock::now();
    const Region region = prepare_region(scan);
    const double setup = std::chrono::duration<double>(Clock::now() - t0).count();
    const Recognition rec = recognize(region);
    md << "| " << n << " | " << setup * 1e3;
    for (const FitResult& c : rec.candidates) md << " | " << c.time_s * 1e3 << " (" << c.evaluations << ")";
    md << " | " << (setup + rec.time_s) * 1e3 << " | " << rec.type << " |\n";
    std::cerr << n << " points done\n";
  }

  md << "\n## Stages of one bump fit (10,000 points)\n\n| stage | density | points | robust scale | iterations | evaluations | ms |\n|---|---|---|---|---|---|---|\n";
  ScanOptions o;
  o.points = 10000, o.noise = 0.05, o.seed = 5, o.with_normals = false;
  const Region region = prepare_region(sample_template(bump, o, 90));
  {
    const FitResult r = fit_template(region, TemplateType::bump);
    for (std::size_t i = 0; i < r.stages.size(); ++i) {
      const StageReport& s = r.stages[i];
      md << "| " << i << " | " << s.density << " | " << s.points << " | " << s.robust_scale << " | " << s.iterations << " | "
         << s.evaluations << " | " << s.time_s * 1e3 << " |\n";
    }
  }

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
  md << "\nThe paper needed 60 s to recognize with a 5 x 5 template on a 1.2 GHz Pentium III.\n";
  std::ofstream(report_path) << md.str();
  std::cout << md.str();
  return 0;
}
