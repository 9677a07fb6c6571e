// ffit detect: every feature of a whole scan, with no region and no start given.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/extend/detect.h"
#include "ffit/extend/report.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/numeric.h"
#include "ffit/templates/shapes.h"

#include "tool.h"

namespace ffit::tool {

int run_detect(int argc, char** argv) {
  std::string input, json_path, labels_path, mesh_path, types = region_type_names(), direction = "reverse",
                                                        base = "auto";
  ffit::DetectOptions options;
  long long iterations = options.fit.max_iterations, screen = static_cast<long long>(options.screen_points),
            candidates = options.max_candidates;
  bool quiet = false;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input), "the scan (point set or mesh)")(
      "types", po::value(&types)->default_value(types), "the template types recognized")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "labels", po::value(&labels_path),
      "write every input point to FILE.ply with an integer property 'feature' (its feature's id, -1 for the base)")(
      "mesh", po::value(&mesh_path),
      "write every feature's T^I and T^O to FILE.ply (vertex properties 'feature' and 'part')")(
      "direction", po::value(&direction)->default_value(direction), "objective: reverse or forward")(
      "base", po::value(&base)->default_value(base),
      "the surface features sit on: auto (chosen), plane, cylinder, sphere or quadric")(
      "max-iterations", po::value(&iterations)->default_value(iterations), "BFGS iterations per stage (1 to 100000)")(
      "screen-points", po::value(&screen)->default_value(screen),
      "points of the scan the candidates are proposed on (1000 to 10000000)")(
      "max-candidates", po::value(&candidates)->default_value(candidates),
      "candidates recognized at most (1 to 10000)")("quiet", po::bool_switch(&quiet), "no progress lines on stderr");
  add_engine_flag(flags);
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("detect", argc, argv, flags, positional, vm, "INPUT [flags]", {{"input", "INPUT"}})) return exit_ok;
  options.types = parse_types(types);
  options.fit.direction = ffit::direction_from_string(direction);
  options.fit.base = base_option(base);
  const ffit::Engine engine = engine_of(vm);
  options.fit.engine = engine;
  if (iterations < 1) throw ffit::InvalidArgument("--max-iterations must be at least 1");
  options.fit.max_iterations = static_cast<int>(bounded(vm, "max-iterations", 1, max_iterations_limit));
  options.screen_points = static_cast<std::size_t>(bounded(vm, "screen-points", 1000, 10000000));
  options.max_candidates = static_cast<int>(bounded(vm, "max-candidates", 1, 10000));
  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--labels", labels_path}, {"--mesh", mesh_path}});
  if (!labels_path.empty() && ffit::geometry_format(labels_path) != "ply")
    throw ffit::InvalidArgument("--labels " + labels_path + ": the labels are written as PLY (expected .ply)");
  if (!mesh_path.empty() && ffit::geometry_format(mesh_path) != "ply")
    throw ffit::InvalidArgument("--mesh " + mesh_path + ": the templates are written as PLY (expected .ply)");

  const auto t_read = std::chrono::steady_clock::now();
  const ffit::Geometry whole = ffit::read_geometry(input, read_options);
  const double read_s = ffit::seconds_since(t_read);
  if (!quiet)
    options.on_candidate = [](const ffit::DetectCandidate& c, std::size_t tried, std::size_t total, std::size_t kept) {
      std::cerr << "detect: candidate " << tried << " of " << total << " (" << c.seed << ", " << c.points
                << " points): " << c.outcome << "; " << kept << (kept == 1 ? " feature" : " features") << " kept\n";
    };
  const ffit::Detection found = ffit::detect(whole, input, options);

  json report = json::parse(ffit::detection_report(found));
  report["input"] = input_json(input, whole);
  report["read_time_s"] = read_s;
  Outputs out;
  if (!labels_path.empty()) ffit::write_geometry(out.files(), labels_path, whole, {}, {{"feature", found.labels}});
  if (!mesh_path.empty()) {
    ffit::Geometry all;
    std::vector<double> part, feature;
    for (const ffit::DetectedFeature& f : found.features) {
      const ffit::Digitized d = ffit::digitize_in_frame(*f.fit.fitted, options.fit.sigma_density, whole.points);
      for (int side = 0; side < 2; ++side) {
        const ffit::Geometry g = ffit::to_geometry(side == 0 ? d.inner : d.outer);
        const auto offset = static_cast<std::uint32_t>(all.points.size());
        all.points.insert(all.points.end(), g.points.begin(), g.points.end());
        for (ffit::Face face : g.faces) all.faces.push_back({face[0] + offset, face[1] + offset, face[2] + offset});
        part.insert(part.end(), g.points.size(), side);
        feature.insert(feature.end(), g.points.size(), f.id);
      }
    }
    ffit::write_geometry(out.files(), mesh_path, all, {{"part", part}, {"feature", feature}});
  }
  out.report(report, json_path);
  out.commit();
  std::size_t labelled = 0;
  for (int l : found.labels) labelled += l >= 0;
  char text[200];
  std::snprintf(text, sizeof text, "detected: %zu %s in %zu candidates; %zu of %zu points on features, %zu unexplained",
                found.features.size(), found.features.size() == 1 ? "feature" : "features", found.candidates.size(),
                labelled, found.labels.size(), found.unexplained);
  std::cerr << text << "\n";
  for (const ffit::DetectedFeature& f : found.features) {
    const ffit::Vec3 c = f.fit.fitted->pose().center;
    std::snprintf(text, sizeof text, "  %d: %s at (%.6g, %.6g, %.6g), %zu points%s", f.id,
                  ffit::to_string(f.type).c_str(), c.x(), c.y(), c.z(), f.labelled, f.ambiguous ? ", ambiguous" : "");
    std::cerr << text << "\n";
  }
  return exit_ok;
}

} // namespace ffit::tool
