// ffit recognize: every type fitted in a region, and the one the criterion chooses.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/distance/compare.h"
#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/extend/deform.h"
#include "ffit/extend/plot.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/shapes.h"
#include "ffit/version.h"
#include "fit_report.h"

#include "tool.h"

namespace ffit::tool {

int run_recognize(int argc, char** argv) {
  std::string input, roi_text, json_path, mesh_path, types = region_type_names(), direction = "reverse", base = "auto";
  ffit::RecognizeOptions options;
  long long iterations = options.fit.max_iterations;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input), "the scan (point set or mesh)")(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "types", po::value(&types)->default_value(types), "the template types to try")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "mesh", po::value(&mesh_path), "write the recognized template's T^I and T^O to FILE.ply")(
      "direction", po::value(&direction)->default_value(direction), "objective: reverse or forward")(
      "base", po::value(&base)->default_value(base),
      "the surface features sit on: auto (chosen), plane, cylinder, sphere or quadric")(
      "max-iterations", po::value(&iterations)->default_value(iterations), "BFGS iterations per stage (1 to 100000)");
  add_engine_flag(flags);
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("recognize", argc, argv, flags, positional, vm, "INPUT [flags]", {{"input", "INPUT"}})) return exit_ok;
  options.types = parse_types(types);
  options.fit.direction = ffit::direction_from_string(direction);
  options.fit.base = base_option(base);
  options.fit.engine = engine_of(vm);
  if (iterations < 1) throw ffit::InvalidArgument("--max-iterations must be at least 1");
  options.fit.max_iterations = static_cast<int>(bounded(vm, "max-iterations", 1, max_iterations_limit));
  if (!roi_text.empty()) ffit::Roi::parse(roi_text, "--roi");
  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--mesh", mesh_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path);

  const auto t_read = std::chrono::steady_clock::now();
  const ffit::Geometry whole = ffit::read_geometry(input, read_options);
  const double read_s = ffit::seconds_since(t_read);
  const auto t_region = std::chrono::steady_clock::now();
  ffit::RegionSampling how;
  ffit::Geometry region_geometry;
  const ffit::Region region = fit_region(whole, input, roi_text, options.fit.engine, how, region_geometry);
  const double region_s = ffit::seconds_since(t_region);
  const ffit::Recognition rec = ffit::recognize(region, options);
  // a choice among fits that did not all converge is not one to trust: said, and exit status 1
  std::string unconverged;
  for (const ffit::FitResult& c : rec.candidates)
    if (!c.converged)
      unconverged +=
          (unconverged.empty() ? "" : ", ") + ffit::to_string(c.type) + " (" + ffit::to_string(c.status) + ")";
  json report = json::parse(ffit::recognition_report(rec));
  report["region"] = region_json(input, region, &how);
  report["input"] = input_json(input, whole);
  report["read_time_s"] = read_s;
  report["region_time_s"] = region_s;
  Outputs out;
  if (!mesh_path.empty()) {
    for (const ffit::FitResult& c : rec.candidates)
      if (rec.type == c.type)
        write_template_mesh(out.files(), mesh_path, *c.fitted, options.fit.sigma_density, region_geometry);
  }
  out.report(report, json_path);
  out.commit();
  std::cerr << "recognized: " << ffit::to_string(rec.type) << "\n";
  {
    char text[200];
    if (!std::isfinite(rec.margin.runner_up)) // every other hypothesis refused (each candidate's `found` says why)
      std::snprintf(text, sizeof text,
                    "margin: no runner-up (every other hypothesis was refused: see each candidate's found)%s",
                    rec.ambiguous ? "; ambiguous" : "");
    else if (rec.type && rec.margin.runner_up_type) // (where none is the runner-up, it is named once)
      std::snprintf(text, sizeof text, "margin: %.1f ahead of %s, %.1f of none (BIC)%s", rec.margin.runner_up,
                    ffit::to_string(rec.margin.runner_up_type).c_str(), rec.margin.none,
                    rec.ambiguous ? "; ambiguous" : "");
    else
      std::snprintf(text, sizeof text, "margin: %.1f ahead of %s (BIC)%s", rec.margin.runner_up,
                    ffit::to_string(rec.margin.runner_up_type).c_str(), rec.ambiguous ? "; ambiguous" : "");
    std::cerr << text << "\n";
  }
  for (const ffit::FitResult& c : rec.candidates)
    if (rec.type == c.type)
      for (const ffit::FitWarning& w : c.warnings)
        if (w.code != "points_left_out")
          std::cerr << "warning: " << w.code << ": " << ffit::one_line(w.message) << "\n";
  for (const ffit::FitWarning& w : rec.warnings)
    std::cerr << "warning: " << w.code << ": " << ffit::one_line(w.message) << "\n";
  say_left_out(region);
  if (!mesh_path.empty() && !rec.type) std::cerr << "ffit recognize: no feature recognized, so no --mesh written\n";
  if (!unconverged.empty()) {
    std::cerr << "ffit recognize: the fits of " << unconverged
              << " did not converge, so the choice may be wrong; the report says converged: false\n";
    return exit_failed;
  }
  return exit_ok;
}

} // namespace ffit::tool
