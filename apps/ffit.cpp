// ffit: the command-line tool (INTERFACE.md). A thin layer over the library: parse the flags
// (Boost.Program_options), call the library, write the JSON report (nlohmann-json).
// Exit status: 0 done, 1 the work ran but failed, 2 bad usage or bad input, 130 interrupted.
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <memory>
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/distance/distance.h"
#include "ffit/extend/deform.h"
#include "ffit/extend/plot.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/shapes.h"
#include "fit_report.h"

namespace po = boost::program_options;
using nlohmann::json;

namespace {

constexpr int exit_ok = 0;
constexpr int exit_failed = 1;
constexpr int exit_bad_input = 2;
constexpr int exit_interrupted = 130; // 128 + SIGINT, as shells report it

const char* const usage_text =
    "usage: ffit COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  distance A B [--roi ...] [--json FILE]\n"
    "      mean directed Hausdorff distances both ways, Hausdorff distance, sigma of A to B\n"
    "  fit INPUT --template bump|ridge|hole [--roi ...] [--json FILE] [--mesh FILE.ply]\n"
    "      [--distances FILE.ply] [--direction reverse|forward] [--max-iterations N]\n"
    "      fit one template to the region from an automatic start\n"
    "  recognize INPUT [--roi ...] [--types bump,ridge,hole] [--json FILE] [--mesh FILE.ply]\n"
    "      fit every type and report the feature the region holds (or none)\n"
    "  extend INPUT --template tube|ridge --start X,Y,Z [--direction DX,DY,DZ] [--estimator linear|bspline]\n"
    "      [--gate G] [--step S] [--max-steps N] [--roi ...] [--json FILE] [--steps-csv FILE] [--mesh FILE.ply]\n"
    "      [--plot FILE.svg]\n"
    "      track a tube or a ridge from a start point (the paper's extendable template)\n"
    "  deform INPUT --fit FIT.json (--scale NAME=FACTOR | --wave A,L | --straighten)... --out FILE [--json FILE]\n"
    "      edit the scan through the fitted template's parameters (edits compose in the order given)\n"
    "  sample MESH --out FILE [--points N] [--noise S] [--outliers F] [--seed K]\n"
    "      a synthetic scan: points drawn by area over a mesh, with seeded noise and outliers\n"
    "\n"
    "Every command takes --threads N and --max-points N. Run 'ffit COMMAND --help' for the flags of a command.\n";

// A command's output files, written together at its end (all or none, OutputFiles), and its report:
// into the batch for --json FILE, or to stdout for "-" (the default) once the files are in place.
class Outputs {
public:
  ffit::OutputFiles& files() { return files_; }
  void report(const json& report, const std::string& target) {
    // file names that are not UTF-8 are written with U+FFFD rather than failing the run
    const std::string text = report.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
    if (target.empty() || target == "-")
      stdout_text_ = text;
    else
      ffit::write_text_file(files_, target, text);
  }
  void commit() {
    files_.commit();
    std::cout << stdout_text_ << std::flush;
  }

private:
  ffit::OutputFiles files_;
  std::string stdout_text_;
};

// Refuses, before any work, an output into a folder that is not there or onto a folder, two outputs
// to one file, and an output over an input: FLAG=PATH pairs.
void check_paths(const std::vector<std::pair<std::string, std::string>>& inputs,
                 const std::vector<std::pair<std::string, std::string>>& outputs) {
  namespace fs = std::filesystem;
  const auto same = [](const std::string& a, const std::string& b) {
    std::error_code ea, eb;
    const fs::path pa = fs::weakly_canonical(a, ea), pb = fs::weakly_canonical(b, eb);
    return (ea || eb) ? a == b : pa == pb;
  };
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    const auto& [flag, path] = outputs[i];
    if (path.empty() || path == "-") continue;
    std::error_code ec;
    const fs::path folder = fs::path(path).parent_path().empty() ? fs::path(".") : fs::path(path).parent_path();
    if (!fs::is_directory(folder, ec))
      throw ffit::InvalidArgument(flag + " '" + path + "': its folder '" + folder.string() + "' does not exist");
    if (fs::is_directory(path, ec)) throw ffit::InvalidArgument(flag + " '" + path + "' is a folder");
    if (::access(folder.c_str(), W_OK) != 0)
      throw ffit::InvalidArgument(flag + " '" + path + "': its folder '" + folder.string() + "' is not writable");
    for (std::size_t j = 0; j < i; ++j)
      if (!outputs[j].second.empty() && outputs[j].second != "-" && same(outputs[j].second, path))
        throw ffit::InvalidArgument(outputs[j].first + " and " + flag + " name the same file '" + path + "'");
    for (const auto& [in_flag, in_path] : inputs)
      if (same(in_path, path))
        throw ffit::InvalidArgument(flag + " '" + path + "' is the input " + in_flag + ": ffit does not overwrite its inputs");
  }
}

// Flags of every command. --threads N: loops on at most N threads (0, the default: one per core);
// the answers do not depend on it (the parallel loops write by index and reduce in order).
// --max-points N: inputs with more points are refused before they are read.
std::unique_ptr<ffit::ThreadLimit> thread_limit;
ffit::ReadOptions read_options;
void add_common_flags(po::options_description& flags) {
  flags.add_options()("threads", po::value<int>()->default_value(0), "use at most N threads (0: one per core)")(
      "max-points", po::value<double>()->default_value(static_cast<double>(ffit::default_max_points)),
      "refuse inputs of more points than this");
}
void apply_common_flags(const po::variables_map& vm) {
  const int n = vm["threads"].as<int>();
  if (n < 0) throw ffit::InvalidArgument("--threads: expected 0 or a positive count, got " + std::to_string(n));
  thread_limit = std::make_unique<ffit::ThreadLimit>(n);
  const double max_points = vm["max-points"].as<double>();
  if (!(max_points >= 1) || max_points > static_cast<double>(ffit::max_points_limit) || max_points != std::floor(max_points))
    throw ffit::InvalidArgument("--max-points: expected a positive whole number up to " + std::to_string(ffit::max_points_limit));
  read_options.max_points = static_cast<std::size_t>(max_points);
}

// Parses a command's flags; returns false if --help was asked (and printed).
bool parse(const std::string& command, int argc, char** argv, po::options_description& flags,
           const po::positional_options_description& positional, po::variables_map& vm,
           const std::string& synopsis) {
  add_common_flags(flags);
  flags.add_options()("help,h", "show this help");
  po::store(po::command_line_parser(argc, argv).options(flags).positional(positional).run(), vm);
  if (vm.count("help")) {
    std::cout << "usage: ffit " << command << " " << synopsis << "\n\n" << flags;
    return false;
  }
  po::notify(vm);
  apply_common_flags(vm);
  return true;
}


json describe(const std::string& path, const ffit::Geometry& g) {
  return {{"file", path}, {"points", g.points.size()}, {"faces", g.faces.size()},
          {"kind", g.is_mesh() ? "mesh" : "points"}};
}

int run_distance(int argc, char** argv) {
  std::string a_path, b_path, json_path, roi_text;
  double spacing = 0;
  po::options_description flags("flags");
  flags.add_options()("a", po::value(&a_path)->required(), "first input (point set or mesh)")(
      "b", po::value(&b_path)->required(), "second input (point set or mesh)")(
      "roi", po::value(&roi_text), "measure only the part of A inside sphere:X,Y,Z,R or box:XMIN,...,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "hausdorff-spacing", po::value(&spacing)->default_value(0),
      "sample faces this finely for the Hausdorff distance (data units; 0: 1/200 of the bounding diagonal)");
  po::positional_options_description positional;
  positional.add("a", 1).add("b", 1);
  po::variables_map vm;
  if (!parse("distance", argc, argv, flags, positional, vm, "A B [--roi ...] [--json FILE]")) return exit_ok;
  check_paths({{"A", a_path}, {"B", b_path}}, {{"--json", json_path}});

  const auto start = std::chrono::steady_clock::now();
  ffit::Geometry A = ffit::read_geometry(a_path, read_options);
  if (!roi_text.empty()) A = ffit::select_region(A, ffit::Roi::parse(roi_text), a_path);
  const ffit::Geometry B = ffit::read_geometry(b_path, read_options);
  const auto field_a = ffit::make_distance_field(A);
  const auto field_b = ffit::make_distance_field(B);
  if (!(spacing > 0)) spacing = ffit::default_hausdorff_spacing(A, B);
  const double h = std::max(ffit::directed_hausdorff(A, *field_b, spacing),
                            ffit::directed_hausdorff(B, *field_a, spacing));
  json report = {
      {"mdhd_ab", ffit::mdhd(A, *field_b)},
      {"mdhd_ba", ffit::mdhd(B, *field_a)},
      {"hausdorff", h},
      {"sigma_ab", A.points.size() >= 2 ? ffit::sigma(ffit::point_distances(A.points, *field_b)) : 0.0},
      {"a", describe(a_path, A)},
      {"b", describe(b_path, B)},
      {"hausdorff_spacing", spacing},
      {"time_s", ffit::seconds_since(start)}};
  Outputs out;
  out.report(report, json_path);
  out.commit();
  return exit_ok;
}

std::vector<double> to_array(const ffit::Vec3& v) { return {v.x(), v.y(), v.z()}; }

// The parameters of a template with the names of TEMPLATES.md.
json params_json(const ffit::FeatureTemplate& t) {
  const ffit::Pose pose = t.pose();
  json p = {{"center", to_array(pose.center)}, {"normal", to_array(pose.normal())}, {"axis", to_array(pose.axis())}};
  const Eigen::VectorXd q = t.parameters();
  const std::vector<std::string> names = t.parameter_names();
  for (std::size_t i = 6; i < names.size(); ++i) p[names[i]] = q[static_cast<Eigen::Index>(i)];
  return p;
}

json patch_json(const ffit::FeatureTemplate& t) {
  const ffit::Patch* patch = t.base_patch();
  if (!patch) return nullptr;
  return {{"center", to_array(patch->center)}, {"reference", to_array(patch->reference)},
          {"length_x", patch->length_x}, {"length_y", patch->length_y}};
}

json fit_json(const ffit::FitResult& r) {
  json stages = json::array();
  for (const ffit::StageReport& s : r.stages)
    stages.push_back({{"name", s.name}, {"density", s.density}, {"points", s.points}, {"robust_scale", s.robust_scale},
                      {"lambda", s.lambda}, {"objective", s.objective}, {"iterations", s.iterations},
                      {"evaluations", s.evaluations}, {"status", ffit::to_string(s.status)}, {"time_s", s.time_s}});
  return {{"template", ffit::to_string(r.type)},
          {"params", params_json(*r.fitted)},
          {"patch", patch_json(*r.fitted)},
          {"start", params_json(*r.start)},
          {"direction", ffit::to_string(r.direction)},
          {"objective", r.objective},
          {"sigma", r.sigma},
          {"sigma_cap", r.robust_cap},
          {"mdhd", r.mdhd},
          {"mdhd_reverse", r.mdhd_reverse},
          {"void_distance", r.void_distance},
          {"iterations", r.iterations},
          {"evaluations", r.evaluations},
          {"converged", r.converged},
          {"status", ffit::to_string(r.status)},
          {"stages", stages},
          {"time_s", r.time_s}};
}

json region_json(const std::string& path, const ffit::Region& region) {
  return {{"file", path}, {"points", region.points.size()}, {"noise", region.noise * region.scale},
          {"spacing", region.spacing * region.scale},
          {"isolated", std::count(region.outlier.begin(), region.outlier.end(), 1)}};
}

// The region of INPUT that --roi selects (the whole input without it).
ffit::Geometry read_region(const std::string& path, const std::string& roi_text) {
  const ffit::Geometry input = ffit::read_geometry(path, read_options);
  return ffit::select_region(input, roi_text.empty() ? ffit::Roi{} : ffit::Roi::parse(roi_text), path);
}

std::vector<ffit::TemplateType> parse_types(const std::string& list) {
  std::vector<ffit::TemplateType> types;
  std::stringstream items(list);
  std::string item;
  while (std::getline(items, item, ',')) {
    const ffit::TemplateType t = ffit::template_type_from_string(item);
    if (t == ffit::TemplateType::tube) throw ffit::InvalidArgument("--types: tubes are fitted by 'ffit extend'");
    types.push_back(t);
  }
  if (types.empty()) throw ffit::InvalidArgument("--types: name at least one of bump, ridge, hole");
  return types;
}

// The fitted T^I and T^O as one mesh, with a vertex property `part` (0 for T^I, 1 for T^O).
void write_template_mesh(ffit::OutputFiles& files, const std::string& path, const ffit::FeatureTemplate& t, int density) {
  const ffit::Digitized d = t.digitize(density);
  ffit::Geometry g = ffit::to_geometry(d.inner);
  const ffit::Geometry outer = ffit::to_geometry(d.outer);
  const auto offset = static_cast<std::uint32_t>(g.points.size());
  std::vector<double> part(g.points.size(), 0.0);
  for (std::size_t i = 0; i < outer.points.size(); ++i) {
    g.points.push_back(outer.points[i]);
    g.normals.push_back(outer.normals[i]);
    part.push_back(1.0);
  }
  for (ffit::Face f : outer.faces) g.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  ffit::write_geometry(files, path, g, {{"part", part}});
}

// The region's points with their exact distance to the fitted T^I (a heat map).
void write_distances(ffit::OutputFiles& files, const std::string& path, const ffit::Geometry& region, const ffit::FeatureTemplate& t, int density) {
  const ffit::MeshDistance field(t.digitize(density).inner);
  ffit::Geometry points;
  points.points = region.points;
  points.normals = region.normals;
  ffit::write_geometry(files, path, points, {{"distance", ffit::point_distances(region.points, field)}});
}

int run_fit(int argc, char** argv) {
  std::string input, template_name, roi_text, json_path, mesh_path, distances_path, direction = "reverse";
  ffit::FitOptions options;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input)->required(), "the scan (point set or mesh)")(
      "template", po::value(&template_name)->required(), "bump, ridge or hole")(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "mesh", po::value(&mesh_path), "write the fitted T^I and T^O (vertex property 'part') to FILE.ply")(
      "distances", po::value(&distances_path), "write the region's points with their 'distance' to T^I to FILE.ply")(
      "direction", po::value(&direction)->default_value(direction), "objective: reverse (data to template) or forward (the paper's)")(
      "density", po::value(&options.fine_density)->default_value(options.fine_density), "density of the fine stage")(
      "max-iterations", po::value(&options.max_iterations)->default_value(options.max_iterations), "BFGS iterations per stage");
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("fit", argc, argv, flags, positional, vm, "INPUT --template bump|ridge|hole [flags]")) return exit_ok;
  const ffit::TemplateType type = ffit::template_type_from_string(template_name);
  if (type == ffit::TemplateType::tube) throw ffit::InvalidArgument("--template tube: tubes are fitted by 'ffit extend'");
  options.direction = ffit::direction_from_string(direction);
  if (options.fine_density < 5 || options.fine_density > 400) throw ffit::InvalidArgument("--density must be in [5, 400]");
  if (options.max_iterations < 1) throw ffit::InvalidArgument("--max-iterations must be at least 1");
  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--mesh", mesh_path}, {"--distances", distances_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path);
  if (!distances_path.empty()) ffit::check_geometry_ending(distances_path);

  const ffit::Geometry region_geometry = read_region(input, roi_text);
  const ffit::Region region = ffit::prepare_region(region_geometry, input);
  const ffit::FitResult result = ffit::fit_template(region, type, options);
  json report = fit_json(result);
  report["region"] = region_json(input, region);
  Outputs out;
  if (!mesh_path.empty()) write_template_mesh(out.files(), mesh_path, *result.fitted, options.sigma_density);
  if (!distances_path.empty()) write_distances(out.files(), distances_path, region_geometry, *result.fitted, options.sigma_density);
  out.report(report, json_path);
  out.commit();
  if (!result.converged)
    std::cerr << "ffit fit: did not converge (status " << ffit::to_string(result.status) << "; the report says converged: false)\n";
  return result.converged ? exit_ok : exit_failed;
}

int run_recognize(int argc, char** argv) {
  std::string input, roi_text, json_path, mesh_path, types = "bump,ridge,hole", direction = "reverse";
  ffit::RecognizeOptions options;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input)->required(), "the scan (point set or mesh)")(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "types", po::value(&types)->default_value(types), "the template types to try")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "mesh", po::value(&mesh_path), "write the recognized template's T^I and T^O to FILE.ply")(
      "direction", po::value(&direction)->default_value(direction), "objective: reverse or forward")(
      "max-iterations", po::value(&options.fit.max_iterations)->default_value(options.fit.max_iterations), "BFGS iterations per stage");
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("recognize", argc, argv, flags, positional, vm, "INPUT [flags]")) return exit_ok;
  options.types = parse_types(types);
  options.fit.direction = ffit::direction_from_string(direction);
  if (options.fit.max_iterations < 1) throw ffit::InvalidArgument("--max-iterations must be at least 1");
  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--mesh", mesh_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path);

  const ffit::Region region = ffit::prepare_region(read_region(input, roi_text), input);
  const ffit::Recognition rec = ffit::recognize(region, options);
  json candidates = json::array();
  for (const ffit::FitResult& c : rec.candidates) candidates.push_back(fit_json(c));
  json report = {{"type", rec.type}, {"candidates", candidates}, {"plane_sigma", rec.plane_sigma},
                 {"region", region_json(input, region)}, {"time_s", rec.time_s}};
  Outputs out;
  if (!mesh_path.empty()) {
    for (const ffit::FitResult& c : rec.candidates)
      if (ffit::to_string(c.type) == rec.type) write_template_mesh(out.files(), mesh_path, *c.fitted, options.fit.sigma_density);
  }
  out.report(report, json_path);
  out.commit();
  std::cerr << "recognized: " << rec.type << "\n";
  return exit_ok;
}

// `count` comma-separated finite numbers.
std::vector<double> parse_numbers(const std::string& text, const std::string& flag, std::size_t count, const std::string& form) {
  std::stringstream in(text);
  std::string item;
  std::vector<double> v;
  const std::string problem = flag + " '" + text + "': expected " + form + " (" + std::to_string(count) + " finite numbers)";
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double x = 0;
    try {
      x = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(x)) throw ffit::InvalidArgument(problem);
    v.push_back(x);
  }
  if (v.size() != count || (!text.empty() && text.back() == ',')) throw ffit::InvalidArgument(problem);
  return v;
}

// "X,Y,Z" as a vector.
ffit::Vec3 parse_vec3(const std::string& text, const std::string& flag) {
  const std::vector<double> v = parse_numbers(text, flag, 3, "X,Y,Z");
  return {v[0], v[1], v[2]};
}

int run_extend(int argc, char** argv) {
  std::string input, template_name, start_text, direction_text, estimator = "bspline", roi_text, json_path, csv_path, mesh_path,
      plot_path;
  ffit::TrackOptions options;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input)->required(), "the scan (point set or mesh)")(
      "template", po::value(&template_name)->required(), "tube or ridge")(
      "start", po::value(&start_text)->required(), "X,Y,Z: a point on or inside the tube (on or near the ridge's crest) where tracking begins")(
      "direction", po::value(&direction_text), "DX,DY,DZ: track this way only (default: both ways from the start)")(
      "estimator", po::value(&estimator)->default_value(estimator), "next-pose estimator: linear or bspline")(
      "gate", po::value(&options.gate)->default_value(0.0), "stop when a step's objective exceeds G (0: 2.5 noise levels)")(
      "step", po::value(&options.step)->default_value(0.0), "advance per step (0: 0.8 radii or half-widths)")(
      "max-steps", po::value(&options.max_steps)->default_value(options.max_steps), "steps per direction")(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "steps-csv", po::value(&csv_path), "write one line per step to FILE.csv")(
      "mesh", po::value(&mesh_path), "write the swept surface to FILE.ply")(
      "plot", po::value(&plot_path), "write per-step objective and time to FILE.svg");
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("extend", argc, argv, flags, positional, vm, "INPUT --template tube|ridge --start X,Y,Z [flags]")) return exit_ok;
  if (template_name != "tube" && template_name != "ridge")
    throw ffit::InvalidArgument("--template '" + template_name + "': extend tracks a tube or a ridge");
  const bool ridge = template_name == "ridge";
  const ffit::Vec3 start = parse_vec3(start_text, "--start");
  if (!direction_text.empty()) {
    const ffit::Vec3 d = parse_vec3(direction_text, "--direction");
    if (!(d.norm() > 0)) throw ffit::InvalidArgument("--direction must not be the zero vector");
    options.direction = d;
  }
  options.estimator = ffit::estimator_from_string(estimator);
  if (!(options.gate >= 0) || !(options.step >= 0)) throw ffit::InvalidArgument("--gate and --step must not be negative");
  if (options.max_steps < 1 || options.max_steps > 100000) throw ffit::InvalidArgument("--max-steps must be in [1, 100000]");
  options.progress = [](const ffit::TrackStep& s, int count) {
    std::fprintf(stderr, "step %d/..., objective %.6g, %.2f ms\n", count, s.objective, 1e3 * s.time_s);
  };

  check_paths({{"INPUT", input}}, {{"--json", json_path}, {"--steps-csv", csv_path}, {"--mesh", mesh_path}, {"--plot", plot_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path); // before any work
  const ffit::Geometry region = read_region(input, roi_text);
  const ffit::PointSetDistance data(region.points);
  const ffit::Track track = ridge ? ffit::track_ridge(data, start, options, input) : ffit::track_tube(data, start, options, input);
  const auto vec = [](const ffit::Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  json steps = json::array();
  for (const ffit::TrackStep& s : track.steps) {
    json step = {{"index", s.index}, {"center", vec(s.center)}, {"axis", vec(s.axis)}};
    if (ridge) {
      step["normal"] = vec(s.normal);
      step["height"] = s.height;
      step["half_width"] = s.half_width;
    } else {
      step["radius"] = s.radius;
    }
    step["objective"] = s.objective;
    step["iterations"] = s.iterations;
    step["prediction_error"] = s.prediction_error;
    step["points"] = s.points;
    step["time_s"] = s.time_s;
    steps.push_back(step);
  }
  json report = {{"template", template_name}, {"estimator", ffit::to_string(options.estimator)}, {"steps", steps},
                 {"stopped_because", track.stopped_because}, {"stopped_back", track.stopped_back}, {"closed", track.closed},
                 {"length", track.length}, {"step", track.step}, {"gate", track.gate}, {"noise", track.noise},
                 {"time_s", track.time_s}, {"region", describe(input, region)}};
  // the outputs are made before any is written, so that a failure leaves none behind
  std::string csv_text, plot_text;
  if (!csv_path.empty()) {
    std::ostringstream csv;
    csv << (ridge ? "index,x,y,z,axis_x,axis_y,axis_z,normal_x,normal_y,normal_z,height,half_width"
                  : "index,x,y,z,axis_x,axis_y,axis_z,radius")
        << ",objective,iterations,prediction_error,points,time_ms\n";
    csv.precision(10);
    for (const ffit::TrackStep& s : track.steps) {
      csv << s.index << ',' << s.center.x() << ',' << s.center.y() << ',' << s.center.z() << ',' << s.axis.x() << ',' << s.axis.y()
          << ',' << s.axis.z() << ',';
      if (ridge)
        csv << s.normal.x() << ',' << s.normal.y() << ',' << s.normal.z() << ',' << s.height << ',' << s.half_width;
      else
        csv << s.radius;
      csv << ',' << s.objective << ',' << s.iterations << ',' << s.prediction_error << ',' << s.points << ',' << 1e3 * s.time_s << '\n';
    }
    csv_text = csv.str();
  }
  if (!plot_path.empty()) plot_text = ffit::steps_svg(track, input);
  ffit::Geometry swept;
  if (!mesh_path.empty() && track.steps.size() >= (track.closed ? 3u : 2u)) swept = ffit::to_geometry(ffit::swept_surface(track));
  Outputs out;
  if (!csv_path.empty()) ffit::write_text_file(out.files(), csv_path, csv_text);
  if (!plot_path.empty()) ffit::write_text_file(out.files(), plot_path, plot_text);
  if (!swept.points.empty()) ffit::write_geometry(out.files(), mesh_path, swept);
  out.report(report, json_path);
  out.commit();
  return track.steps.size() >= 2 ? exit_ok : exit_failed;
}

// ---- deform ------------------------------------------------------------------------------------

int run_deform(int argc, char** argv) {
  std::string input, fit_path, out_path, json_path;
  std::vector<std::string> scales, waves;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input)->required(), "the scan to edit (point set or mesh)")(
      "fit", po::value(&fit_path)->required(), "FIT.json: the report of 'ffit fit', 'recognize' or 'extend' on INPUT")(
      "scale", po::value(&scales)->composing(), "NAME=FACTOR: multiply a parameter (radius, height, radius_u, radius_v, half_width, depth)")(
      "wave", po::value(&waves)->composing(), "AMPLITUDE,WAVELENGTH: displace a tube's path sideways by a sine of its arc length")(
      "straighten", po::bool_switch(), "unroll a tube's path into a straight line of the same length")(
      "out", po::value(&out_path)->required(), "the edited scan (.ply, .off or .xyz; a mesh keeps its faces)")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")("help,h", "show this help");
  add_common_flags(flags);
  po::positional_options_description positional;
  positional.add("input", 1);
  // the edits in the order given: from the parsed options, not the variables map
  const po::parsed_options parsed = po::command_line_parser(argc, argv).options(flags).positional(positional).run();
  po::variables_map vm;
  po::store(parsed, vm);
  if (vm.count("help")) {
    std::cout << "usage: ffit deform INPUT --fit FIT.json (--scale NAME=FACTOR | --wave A,L | --straighten)... --out FILE\n\n" << flags;
    return exit_ok;
  }
  po::notify(vm);
  apply_common_flags(vm);
  std::vector<ffit::Edit> edits;
  json edit_list = json::array();
  for (const po::option& o : parsed.options) {
    if (o.string_key == "scale") {
      const std::string& text = o.value.at(0);
      const std::size_t eq = text.find('=');
      if (eq == std::string::npos || eq == 0) throw ffit::InvalidArgument("--scale '" + text + "': expected NAME=FACTOR");
      const double factor = parse_numbers(text.substr(eq + 1), "--scale " + text.substr(0, eq), 1, "FACTOR")[0];
      if (!(factor > 0)) throw ffit::InvalidArgument("--scale '" + text + "': the factor must be positive");
      edits.push_back(ffit::Edit::scale(text.substr(0, eq), factor));
      edit_list.push_back({{"scale", text.substr(0, eq)}, {"factor", factor}});
    } else if (o.string_key == "wave") {
      const std::vector<double> v = parse_numbers(o.value.at(0), "--wave", 2, "AMPLITUDE,WAVELENGTH");
      if (!(v[1] > 0)) throw ffit::InvalidArgument("--wave '" + o.value.at(0) + "': the wavelength must be positive");
      edits.push_back(ffit::Edit::wave(v[0], v[1]));
      edit_list.push_back({{"wave", {{"amplitude", v[0]}, {"wavelength", v[1]}}}});
    } else if (o.string_key == "straighten") {
      edits.push_back(ffit::Edit::straighten());
      edit_list.push_back("straighten");
    }
  }
  if (edits.empty()) throw ffit::InvalidArgument("no edit given: --scale NAME=FACTOR, --wave A,L or --straighten");

  check_paths({{"INPUT", input}, {"--fit", fit_path}}, {{"--out", out_path}, {"--json", json_path}});
  ffit::check_geometry_ending(out_path); // before any work
  const auto t0 = std::chrono::steady_clock::now();
  const ffit::cli::FittedFeature feature = ffit::cli::read_fit(fit_path);
  ffit::Geometry geometry = ffit::read_geometry(input, read_options);
  std::vector<ffit::Vec3> points, normals;
  for (const ffit::Point& p : geometry.points) points.push_back(ffit::to_eigen(p));
  if (geometry.has_normals())
    for (const ffit::Vector& n : geometry.normals) normals.push_back(ffit::to_eigen(n));
  const std::vector<ffit::Vec3> moved = feature.is_track ? ffit::deform(points, feature.track, edits, {}, normals)
                                                         : ffit::deform(points, *feature.single, edits);
  std::size_t count = 0;
  double largest = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!moved[i].allFinite()) throw ffit::InvalidInput(fit_path, "does not describe a feature of " + input + " (an edit gave a point that is not finite)");
    const double d = (moved[i] - points[i]).norm();
    count += d > 0;
    largest = std::max(largest, d);
    geometry.points[i] = ffit::to_point(moved[i]);
  }
  // a mesh's normals follow its moved faces; a point set's file normals no longer hold
  if (geometry.is_mesh())
    geometry.normals = ffit::vertex_normals(geometry.points, geometry.faces);
  else
    geometry.normals.clear();
  json report = {{"input", describe(input, geometry)}, {"fit", fit_path}, {"template", ffit::to_string(feature.is_track ? feature.track.type : feature.single->type())},
                 {"edits", edit_list}, {"moved", count}, {"largest_move", largest}, {"out", out_path},
                 {"time_s", std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()}};
  Outputs out;
  ffit::write_geometry(out.files(), out_path, geometry);
  out.report(report, json_path);
  out.commit();
  std::cerr << "deform: moved " << count << " of " << points.size() << " points\n";
  return exit_ok;
}

int run_sample(int argc, char** argv) {
  std::string mesh_path, out_path;
  ffit::ScanOptions options;
  po::options_description flags("flags");
  flags.add_options()("mesh", po::value(&mesh_path)->required(), "the surface to sample (a triangle mesh)")(
      "out", po::value(&out_path)->required(), "the scan to write (.xyz, .ply or .off)")(
      "points", po::value(&options.points)->default_value(options.points), "samples drawn by area")(
      "noise", po::value(&options.noise)->default_value(0), "Gaussian noise along the normal (standard deviation, data units)")(
      "outliers", po::value(&options.outlier_fraction)->default_value(0), "extra uniform outliers, as a fraction of --points")(
      "seed", po::value(&options.seed)->default_value(options.seed), "random seed");
  po::positional_options_description positional;
  positional.add("mesh", 1);
  po::variables_map vm;
  if (!parse("sample", argc, argv, flags, positional, vm, "MESH --out FILE [flags]")) return exit_ok;
  if (!(options.noise >= 0) || !(options.outlier_fraction >= 0) || options.outlier_fraction > 10)
    throw ffit::InvalidArgument("--noise must be >= 0 and --outliers in [0, 10]");
  check_paths({{"MESH", mesh_path}}, {{"--out", out_path}});
  ffit::check_geometry_ending(out_path);
  const ffit::Geometry mesh = ffit::read_geometry(mesh_path, read_options);
  if (!mesh.is_mesh()) throw ffit::InvalidInput(mesh_path, "has no faces to sample");
  double area = 0;
  for (const ffit::Face& f : mesh.faces)
    area += std::sqrt(CGAL::squared_area(mesh.points[f[0]], mesh.points[f[1]], mesh.points[f[2]]));
  if (!(area > 0)) throw ffit::InvalidInput(mesh_path, "has no face with an area to sample");
  const ffit::Geometry scan = ffit::sample_surface(mesh, options); // a soup: Klein bottles and non-manifold meshes too
  ffit::write_geometry(out_path, scan);
  return exit_ok;
}

} // namespace

// Ctrl-C (SIGINT) or SIGTERM: the work stops at its next step and nothing is written (exit 130);
// a second signal ends the process at once (still without touching any output's target).
extern "C" void on_stop_signal(int) {
  ffit::request_stop();
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

int main(int argc, char** argv) {
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  if (argc < 2) {
    std::cerr << usage_text;
    return exit_bad_input;
  }
  const std::string command = argv[1];
  try {
    if (command == "--help" || command == "-h" || command == "help") {
      std::cout << usage_text;
      return exit_ok;
    }
    if (command == "--version") {
      std::cout << "ffit 0.1.0\n";
      return exit_ok;
    }
    // The command's own flags start after the command name.
    if (command == "distance") return run_distance(argc - 1, argv + 1);
    if (command == "sample") return run_sample(argc - 1, argv + 1);
    if (command == "fit") return run_fit(argc - 1, argv + 1);
    if (command == "recognize") return run_recognize(argc - 1, argv + 1);
    if (command == "extend") return run_extend(argc - 1, argv + 1);
    if (command == "deform") return run_deform(argc - 1, argv + 1);
    std::cerr << "ffit: error: unknown command '" << command << "' (try 'ffit --help')\n";
    return exit_bad_input;
  } catch (const ffit::Interrupted&) {
    std::cerr << "ffit " << command << ": interrupted; no output written\n";
    return exit_interrupted;
  } catch (const po::error& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidInput& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidArgument& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::IOError& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_failed;
  } catch (const std::exception& e) {
    std::cerr << "ffit " << command << ": internal error: " << e.what() << "\n";
    return exit_failed;
  }
}
