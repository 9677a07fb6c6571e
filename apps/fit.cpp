// ffit fit: one template fitted in a region.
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

int run_fit(int argc, char** argv) {
  std::string input, template_name, roi_text, json_path, mesh_path, distances_path, direction = "reverse",
                                                                                    base = "auto";
  ffit::FitOptions options;
  long long density = options.fine_density, iterations = options.max_iterations;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input), "the scan (point set or mesh)")(
      "template", po::value(&template_name)->required(), region_type_names(", ").c_str())(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "mesh", po::value(&mesh_path), "write the fitted T^I and T^O (vertex property 'part') to FILE.ply")(
      "distances", po::value(&distances_path), "write the region's points with their 'distance' to T^I to FILE.ply")(
      "direction", po::value(&direction)->default_value(direction),
      "objective: reverse (data to template) or forward (the paper's)")(
      "base", po::value(&base)->default_value(base),
      "the surface the feature sits on: auto (chosen), plane, cylinder, sphere or quadric")(
      "density", po::value(&density)->default_value(density), "density of the fine stage (5 to 400)")(
      "max-iterations", po::value(&iterations)->default_value(iterations), "BFGS iterations per stage (1 to 100000)");
  add_engine_flag(flags);
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("fit", argc, argv, flags, positional, vm, "INPUT --template " + region_type_names("|") + " [flags]",
             {{"input", "INPUT"}}))
    return exit_ok;
  const ffit::TemplateType type = ffit::template_type_from_string(template_name);
  if (!ffit::template_kind(type).fitted_in_region())
    throw ffit::InvalidArgument("--template " + template_name + ": " + template_name + "s are not fitted in a region" +
                                " (" + template_name + "s are fitted by 'ffit extend')");
  options.direction = ffit::direction_from_string(direction);
  options.base = base_option(base);
  options.engine = engine_of(vm);
  if (density < 5 || density > 400) throw ffit::InvalidArgument("--density must be in [5, 400]");
  if (iterations < 1) throw ffit::InvalidArgument("--max-iterations must be at least 1");
  options.fine_density = static_cast<int>(density);
  options.max_iterations = static_cast<int>(bounded(vm, "max-iterations", 1, max_iterations_limit));
  if (!roi_text.empty()) ffit::Roi::parse(roi_text, "--roi"); // before any work
  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--mesh", mesh_path}, {"--distances", distances_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path);
  if (!distances_path.empty()) ffit::check_geometry_ending(distances_path);

  const ffit::Geometry whole = ffit::read_geometry(input, read_options);
  ffit::RegionSampling how;
  ffit::Geometry region_geometry;
  const ffit::Region region = fit_region(whole, input, roi_text, options.engine, how, region_geometry);
  const ffit::FitResult result = ffit::fit_template(region, type, options);
  json report = json::parse(ffit::fit_report(result));
  report["region"] = region_json(input, region, &how);
  report["input"] = input_json(input, whole);
  Outputs out;
  if (!mesh_path.empty())
    write_template_mesh(out.files(), mesh_path, *result.fitted, options.sigma_density, region_geometry);
  if (!distances_path.empty())
    write_distances(out.files(), distances_path, region_geometry, *result.fitted, options.sigma_density,
                    options.engine);
  out.report(report, json_path);
  out.commit();
  say_left_out(region);
  // (a feature that is not there needs no warnings: its one line says so)
  for (const ffit::FitWarning& w : result.warnings)
    if (result.found && w.code != "not_converged" && w.code != "points_left_out")
      std::cerr << "warning: " << w.code << ": " << ffit::one_line(w.message) << "\n";
  if (result.converged && !result.found) {
    char numbers[160];
    std::snprintf(numbers, sizeof numbers, " (sigma %.4g, the base plane's %.4g)", result.sigma, result.plane_sigma);
    std::cerr << ffit::one_line("ffit fit: no such feature: no " + template_name + " in the region of " + input + ": " +
                                result.failure + numbers + "; the report says found: false")
              << "\n";
    return exit_failed;
  }
  if (!result.converged)
    std::cerr << "ffit fit: did not converge (status " << ffit::to_string(result.status)
              << "; the report says converged: false)\n";
  return result.converged ? exit_ok : exit_failed;
}

} // namespace ffit::tool
