// ffit: the command-line tool (INTERFACE.md). A thin layer over the library: parse the flags
// (Boost.Program_options), check every output and number before any work, call the library,
// write the JSON report (nlohmann-json).
// Exit status: 0 done, 1 the work ran but failed, 2 bad usage or bad input, 130 interrupted.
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

namespace po = boost::program_options;
using nlohmann::json;

namespace {

constexpr int exit_ok = 0;
constexpr int exit_failed = 1;
constexpr int exit_bad_input = 2;
constexpr int exit_interrupted = 130; // 128 + SIGINT, as shells report it

// The bounds every count flag is checked against before any work.
constexpr long long max_threads = 1024;
constexpr long long max_iterations_limit = 100000;

const char* const usage_text =
    "usage: ffit COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  distance A B [--roi ...] [--json FILE]\n"
    "      mean directed Hausdorff distances both ways, Hausdorff distance, sigma of A to B\n"
    "  fit INPUT --template TYPE [--roi ...] [--json FILE] [--mesh FILE.ply]\n"
    "      [--distances FILE.ply] [--direction reverse|forward] [--base B] [--max-iterations N]\n"
    "      fit one template to the region from an automatic start\n"
    "  recognize INPUT [--roi ...] [--types TYPE,...] [--base B] [--json FILE] [--mesh FILE.ply]\n"
    "      fit every type and report the feature the region holds (or none)\n"
    "  extend INPUT --template tube|ridge --start X,Y,Z [--direction DX,DY,DZ] [--estimator linear|bspline]\n"
    "      [--gate G] [--step S] [--max-steps N] [--roi ...] [--json FILE] [--steps-csv FILE] [--mesh FILE.ply]\n"
    "      [--plot FILE.svg] [--no-branches]\n"
    "      track a tube (with its branches: the whole tree) or a ridge from a start point (the paper's\n"
    "      extendable template)\n"
    "  deform INPUT --fit FIT.json (--scale NAME=FACTOR | --wave A,L | --straighten)... --out FILE [--json FILE]\n"
    "      edit the scan through the fitted template's parameters (edits compose in the order given)\n"
    "  sample MESH --out FILE [--points N] [--noise S] [--outliers F] [--seed K]\n"
    "      a synthetic scan: points drawn by area over a mesh, with seeded noise and outliers\n"
    "\n"
    "Every command takes --threads N and --max-points N. Run 'ffit COMMAND --help' for the flags of a command.\n"
    "TYPE is a template type fitted in a region: ";

// A number of a result that is not finite: an overflow somewhere, never written as null.
using ffit::Overflow;

// Refuses a report holding a number that is not finite (JSON would write it as null).
using ffit::check_finite;

// A command's outputs, written together at its end (all or none, OutputFiles): the report to
// --json FILE, or to stdout for "-" (the default), among them.
class Outputs {
 public:
  ffit::OutputFiles& files() { return files_; }
  void report(const json& report, const std::string& target) {
    check_finite(report, "");
    // file names that are not UTF-8 are written with U+FFFD rather than failing the run
    ffit::write_text_file(files_, target.empty() ? "-" : target,
                          report.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
  }
  void commit() { files_.commit(); }

 private:
  ffit::OutputFiles files_;
};

// An output flag: its name and the path given ('-': standard output).
struct OutputFlag {
  std::string flag, path;
};

// Refuses, before any work, an output that cannot be written where it names (resolve_output),
// two outputs to one target, and an output over an input.
void check_paths(const std::vector<std::pair<std::string, std::string>>& inputs,
                 const std::vector<OutputFlag>& outputs) {
  // a named pipe is read once: it cannot be two inputs
  for (std::size_t i = 0; i < inputs.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) {
      const std::string identity = ffit::file_identity(inputs[i].second);
      if (!identity.empty() && identity == ffit::file_identity(inputs[j].second) && ffit::is_stream(inputs[i].second))
        throw ffit::InvalidArgument(inputs[j].first + " and " + inputs[i].first +
                                    " are the same named pipe or device '" + inputs[i].second +
                                    "', which can be read only once");
    }
  std::vector<std::pair<const OutputFlag*, ffit::OutputTarget>> seen;
  for (const OutputFlag& o : outputs) {
    if (o.path.empty()) continue;
    const ffit::OutputTarget target = ffit::resolve_output(o.path, o.flag);
    for (const auto& [other, t] : seen)
      if (t.identity == target.identity && !(t.shareable && target.shareable)) {
        if (target.kind == ffit::OutputTarget::Kind::stream)
          throw ffit::InvalidArgument(
              other->flag + " and " + o.flag + " both write to " +
              (target.fd == 1 ? std::string("standard output") : "descriptor " + std::to_string(target.fd)) +
              (other->flag == "--json" && other->path == "-" ? " (the report goes there unless --json names a file)"
                                                             : ""));
        throw ffit::InvalidArgument(other->flag + " and " + o.flag + " name the same file '" + o.path + "'");
      }
    for (const auto& [in_flag, in_path] : inputs) {
      const std::string identity = ffit::file_identity(in_path);
      if (!identity.empty() && identity == target.identity)
        throw ffit::InvalidArgument(o.flag + " '" + o.path + "' is the input " + in_flag +
                                    ": ffit does not overwrite its inputs");
    }
    seen.emplace_back(&o, target);
  }
}

// Flags of every command. --threads N: loops on at most N threads (0, the default: one per core);
// the answers do not depend on it (the parallel loops write by index and reduce in order).
// --max-points N: inputs with more points are refused before they are read.
std::unique_ptr<ffit::ThreadLimit> thread_limit;
ffit::ReadOptions read_options;
void add_common_flags(po::options_description& flags) {
  flags.add_options()("threads", po::value<long long>()->default_value(0),
                      "use at most N threads (0: one per core; at most 1024)")(
      "max-points", po::value<double>()->default_value(static_cast<double>(ffit::default_max_points)),
      "refuse inputs of more points than this");
}

// A whole number flag within [lo, hi].
long long bounded(const po::variables_map& vm, const std::string& flag, long long lo, long long hi) {
  const long long n = vm[flag].as<long long>();
  if (n < lo || n > hi)
    throw ffit::InvalidArgument("--" + flag + " " + std::to_string(n) + ": expected a whole number from " +
                                std::to_string(lo) + " to " + std::to_string(hi));
  return n;
}

// --engine on the commands that measure distances: cgal (the default) or embree where built.
void add_engine_flag(po::options_description& flags) {
  flags.add_options()("engine", po::value<std::string>()->default_value("cgal"),
                      "distance engine: cgal, or embree where ffit was built with it");
}
ffit::Engine engine_of(const po::variables_map& vm) {
  const ffit::Engine engine = ffit::engine_from_string(vm["engine"].as<std::string>());
  try {
    ffit::require_engine(engine);
  } catch (const ffit::InvalidArgument& e) {
    throw ffit::InvalidArgument("--engine " + ffit::to_string(engine) + ": " + e.what());
  }
  return engine;
}

void apply_common_flags(const po::variables_map& vm) {
  for (const auto& [name, value] : vm) { // every number flag: finite (inf and nan parse as doubles)
    const double* x = boost::any_cast<double>(&value.value());
    if (x && !std::isfinite(*x))
      throw ffit::InvalidArgument("--" + name + " " + std::to_string(*x) + ": expected a finite number");
  }
  const long long n = bounded(vm, "threads", 0, max_threads);
  thread_limit = std::make_unique<ffit::ThreadLimit>(static_cast<int>(n));
  ffit::start_worker_threads(); // (while the input is read)
  const double max_points = vm["max-points"].as<double>();
  if (!(max_points >= 1) || max_points > static_cast<double>(ffit::max_points_limit) ||
      max_points != std::floor(max_points))
    throw ffit::InvalidArgument("--max-points: expected a positive whole number up to " +
                                std::to_string(ffit::max_points_limit));
  read_options.max_points = static_cast<std::size_t>(max_points);
  read_options.limit_name = "--max-points";
}

// Parses a command's flags; returns false if --help was asked (and printed). `operands` are the
// positional operands that must be there (their flag names and what the usage calls them).
bool parse(const std::string& command, int argc, char** argv, po::options_description& flags,
           const po::positional_options_description& positional, po::variables_map& vm, const std::string& synopsis,
           const std::vector<std::pair<std::string, std::string>>& operands, po::parsed_options* parsed_out = nullptr) {
  add_common_flags(flags);
  flags.add_options()("help,h", "show this help");
  po::parsed_options parsed(&flags);
  try {
    parsed = po::command_line_parser(argc, argv).options(flags).positional(positional).run();
  } catch (const po::too_many_positional_options_error&) {
    // a flag after '--', where every word is an operand (POSIX): said, with the way to write it
    for (int i = 1; i < argc; ++i)
      if (std::string(argv[i]) == "--")
        for (int j = i + 1; j < argc; ++j)
          if (std::string(argv[j]).rfind("--", 0) == 0 && argv[j][2] != 0)
            throw ffit::InvalidArgument(
                "'" + std::string(argv[j]) +
                "' comes after '--', where every word is a file name: give the flags before '--' (ffit " + command +
                " FLAGS... -- " + argv[i + 1] + ")");
    throw;
  } catch (const po::unknown_option& e) {
    // a file whose name begins with '-'
    const std::string name = e.get_option_name();
    if (ffit::file_identity(name) != "")
      throw ffit::InvalidArgument("unknown flag '" + name + "'; to name the file '" + name + "', write './" + name +
                                  "' or give it last, after '--'");
    throw;
  }
  po::store(parsed, vm);
  if (vm.count("help")) {
    std::cout << "usage: ffit " << command << " " << synopsis << "\n\n" << flags;
    return false;
  }
  for (const auto& [name, shown] : operands)
    if (!vm.count(name))
      throw ffit::InvalidArgument("no " + shown + " given (usage: ffit " + command + " " + synopsis + ")");
  // an empty value given is a mistake (a shell variable unset), never "no such output"
  for (const auto& [name, value] : vm) {
    const std::string* text = boost::any_cast<std::string>(&value.value());
    if (text && text->empty() && !value.defaulted()) {
      for (const auto& [operand, shown] : operands)
        if (operand == name) throw ffit::InvalidArgument(shown + " is an empty file name");
      throw ffit::InvalidArgument("--" + name + " is empty (give a value, or leave the flag out)");
    }
  }
  po::notify(vm);
  apply_common_flags(vm);
  if (parsed_out) *parsed_out = parsed;
  return true;
}

json describe(const std::string& path, const ffit::Geometry& g) {
  return {{"file", path},
          {"points", g.points.size()},
          {"faces", g.faces.size()},
          {"kind", g.is_mesh() ? "mesh" : "points"}};
}

// The whole input as read (before --roi), with its fingerprint: `deform` checks a report against it.
json input_json(const std::string& path, const ffit::Geometry& g) {
  json j = describe(path, g);
  j["fingerprint"] = ffit::fingerprint(g);
  return j;
}

// "1 step", "3 steps"
std::string plural(std::size_t n, const std::string& what) {
  return std::to_string(n) + " " + what + (n == 1 ? "" : "s");
}

int run_distance(int argc, char** argv) {
  std::string a_path, b_path, json_path, roi_text;
  double spacing = 0;
  long long samples = static_cast<long long>(ffit::hausdorff_sample_budget);
  po::options_description flags("flags");
  flags.add_options()("a", po::value(&a_path), "first input (point set or mesh)")("b", po::value(&b_path),
                                                                                  "second input (point set or mesh)")(
      "roi", po::value(&roi_text), "measure only the part of A inside sphere:X,Y,Z,R or box:XMIN,...,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "hausdorff-spacing", po::value(&spacing)->default_value(0),
      "sample faces this finely for the Hausdorff distance (data units; 0: 1/200 of the bounding diagonal)")(
      "hausdorff-samples", po::value(&samples)->default_value(samples),
      "at most this many samples a direction for the Hausdorff distance (1000 to 1000000000; the spacing grows to "
      "fit)");
  add_engine_flag(flags);
  po::positional_options_description positional;
  positional.add("a", 1).add("b", 1);
  po::variables_map vm;
  if (!parse("distance", argc, argv, flags, positional, vm, "A B [--roi ...] [--json FILE]", {{"a", "A"}, {"b", "B"}}))
    return exit_ok;
  const ffit::Engine engine = engine_of(vm);
  if (!(spacing >= 0)) throw ffit::InvalidArgument("--hausdorff-spacing must be 0 (automatic) or a positive length");
  const auto budget = static_cast<std::size_t>(bounded(vm, "hausdorff-samples", 1000, 1000000000));
  const ffit::Roi roi = roi_text.empty() ? ffit::Roi{} : ffit::Roi::parse(roi_text, "--roi");
  check_paths({{"A", a_path}, {"B", b_path}}, {{"--json", json_path}});

  const auto start = std::chrono::steady_clock::now();
  ffit::Geometry A = ffit::read_geometry(a_path, read_options);
  if (!roi_text.empty()) A = ffit::select_region(A, roi, a_path);
  const ffit::Geometry B = ffit::read_geometry(b_path, read_options);
  ffit::CompareOptions options;
  options.hausdorff_spacing = spacing, options.hausdorff_samples = budget, options.engine = engine;
  const ffit::Comparison c = ffit::compare(A, B, options, a_path, b_path); // (in a frame of both)
  json report = {{"mdhd_ab", c.mdhd_ab},
                 {"mdhd_ba", c.mdhd_ba},
                 {"hausdorff", c.hausdorff},
                 {"sigma_ab", c.sigma_ab},
                 {"a", describe(a_path, A)},
                 {"b", describe(b_path, B)},
                 // the spacing the faces were sampled at (what was asked, or coarser where that would take
                 // more than the sample budget): the true Hausdorff distance lies within it above `hausdorff`
                 {"hausdorff_spacing", c.hausdorff_spacing},
                 {"hausdorff_spacing_requested", c.hausdorff_spacing_requested},
                 {"hausdorff_samples", c.hausdorff_samples},
                 {"time_s", ffit::seconds_since(start)}};
  Outputs out;
  out.report(report, json_path);
  out.commit();
  return exit_ok;
}

// --base: auto (none: chosen by the criterion) or a base's name.
std::optional<ffit::BaseType> base_option(const std::string& name) {
  if (name == "auto") return std::nullopt;
  try {
    return ffit::base_type_from_string(name);
  } catch (const ffit::InvalidArgument&) {
    throw ffit::InvalidArgument("--base must be auto, plane, cylinder, sphere or quadric, not '" + name + "'");
  }
}

json region_json(const std::string& path, const ffit::Region& region, const ffit::RegionSampling* how = nullptr) {
  json j = {{"file", path},
            {"points", region.points.size()},
            {"noise", region.noise * region.scale},
            {"spacing", region.spacing * region.scale},
            {"isolated", std::count(region.outlier.begin(), region.outlier.end(), 1)},
            {"detached", region.detached},
            {"thinned", region.thinned}};
  if (how)
    j["sampling"] = {{"method", how->method},
                     {"vertices", how->vertices},
                     {"faces", how->faces},
                     {"samples", how->samples},
                     {"area", how->area},
                     {"surface_faces", how->surface_faces},
                     {"surface_area", how->surface_area},
                     // what the distances to the region measure: "surface" (the mesh cut to the region) or "points"
                     {"distances_to", region.surface_faces > 0 ? "surface" : "points"}};
  return j;
}

// The region of the input that --roi selects (the whole input without it).
ffit::Geometry select(const ffit::Geometry& input, const std::string& path, const std::string& roi_text) {
  return ffit::select_region(input, roi_text.empty() ? ffit::Roi{} : ffit::Roi::parse(roi_text, "--roi"), path);
}

// Says on stderr which of the input's points the region left out (detached, thinned), whatever
// the fit finds.
void say_left_out(const ffit::Region& region) {
  if (const std::optional<ffit::FitWarning> w = ffit::points_left_out(region))
    std::cerr << "warning: " << w->code << ": " << ffit::one_line(w->message) << "\n";
}

// The region a fit sees: a point set's points, a mesh's surface sampled by area with the surface
// cut to the region for its distances (`region_of`, `prepare_region`).
// `samples` receives the points.
ffit::Region fit_region(const ffit::Geometry& input, const std::string& path, const std::string& roi_text,
                        ffit::Engine engine, ffit::RegionSampling& how, ffit::Geometry& samples) {
  ffit::Geometry surface;
  samples = ffit::region_of(input, roi_text.empty() ? ffit::Roi{} : ffit::Roi::parse(roi_text, "--roi"), path, 20000,
                            &how, &surface);
  return ffit::prepare_region(samples, path, engine, &surface);
}

// The types fitted in a region, apart by commas: "bump,ridge,hole,step".
std::string region_type_names(const char* separator = ",") {
  std::string names;
  for (ffit::TemplateType t : ffit::region_types()) names += (names.empty() ? "" : separator) + ffit::to_string(t);
  return names;
}

std::vector<ffit::TemplateType> parse_types(const std::string& list) {
  std::vector<ffit::TemplateType> types;
  std::vector<std::string> names;
  std::size_t at = 0;
  for (;;) {
    const std::size_t comma = list.find(',', at);
    const std::string item = list.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    if (item.empty())
      throw ffit::InvalidArgument("--types '" + list +
                                  "': an empty name (expected names apart by commas, e.g. bump,ridge,hole)");
    const ffit::TemplateType t = ffit::template_type_from_string(item);
    if (!ffit::template_kind(t).fitted_in_region())
      throw ffit::InvalidArgument("--types: " + item + "s are not fitted in a region" +
                                  (t == ffit::TemplateType::tube ? " (tubes are fitted by 'ffit extend')" : ""));
    if (std::find(names.begin(), names.end(), item) != names.end())
      throw ffit::InvalidArgument("--types '" + list + "' names '" + item + "' twice");
    names.push_back(item);
    types.push_back(t);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return types;
}

// The fitted T^I and T^O as one mesh, with a vertex property `part` (0 for T^I, 1 for T^O),
// digitized in the working frame of the region's points (frame.h) and moved back.
void write_template_mesh(ffit::OutputFiles& files, const std::string& path, const ffit::FeatureTemplate& t, int density,
                         const ffit::Geometry& region) {
  const ffit::Digitized d = ffit::digitize_in_frame(t, density, region.points); // (in a frame of the data)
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
void write_distances(ffit::OutputFiles& files, const std::string& path, const ffit::Geometry& region,
                     const ffit::FeatureTemplate& t, int density, ffit::Engine engine) {
  std::vector<ffit::Vec3> points;
  for (const ffit::Point& p : region.points) points.push_back(ffit::to_eigen(p));
  ffit::Geometry out;
  out.points = region.points;
  out.normals = region.normals;
  ffit::write_geometry(files, path, out, {{"distance", ffit::distances_to_template(points, t, density, engine)}});
}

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
                                (type == ffit::TemplateType::tube ? " (tubes are fitted by 'ffit extend')" : ""));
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

// `count` comma-separated finite numbers.
std::vector<double> parse_numbers(const std::string& text, const std::string& flag, std::size_t count,
                                  const std::string& form) {
  std::vector<double> v;
  const std::string problem =
      flag + " '" + text + "': expected " + form + " (" + std::to_string(count) + " finite numbers)";
  std::size_t at = 0;
  for (;;) {
    const std::size_t comma = text.find(',', at);
    const std::string item = text.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    double x = 0;
    if (!ffit::parse_decimal(item, x)) throw ffit::InvalidArgument(problem);
    v.push_back(x);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  if (v.size() != count) throw ffit::InvalidArgument(problem);
  return v;
}

// "X,Y,Z" as a vector.
ffit::Vec3 parse_vec3(const std::string& text, const std::string& flag) {
  const std::vector<double> v = parse_numbers(text, flag, 3, "X,Y,Z");
  return {v[0], v[1], v[2]};
}

int run_extend(int argc, char** argv) {
  std::string input, template_name, start_text, direction_text, estimator = "bspline", roi_text, json_path, csv_path,
                                                                mesh_path, plot_path;
  ffit::TrackOptions options;
  long long max_steps = options.max_steps;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input), "the scan (point set or mesh)")(
      "template", po::value(&template_name)->required(), "tube or ridge")(
      "start", po::value(&start_text)->required(),
      "X,Y,Z: a point on or inside the tube (on or near the ridge's crest) where tracking begins")(
      "direction", po::value(&direction_text), "DX,DY,DZ: track this way only (default: both ways from the start)")(
      "estimator", po::value(&estimator)->default_value(estimator), "next-pose estimator: linear or bspline")(
      "gate", po::value(&options.gate)->default_value(0.0),
      "stop when a step's objective exceeds G (0: 2.5 noise levels)")(
      "step", po::value(&options.step)->default_value(0.0), "advance per step (0: 0.8 radii or half-widths)")(
      "max-steps", po::value(&max_steps)->default_value(max_steps), "steps per direction (1 to 100000)")(
      "roi", po::value(&roi_text), "the region: sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "steps-csv", po::value(&csv_path), "write one line per step to FILE.csv ('-': stdout)")(
      "mesh", po::value(&mesh_path), "write the swept surface to FILE.ply")(
      "plot", po::value(&plot_path), "write per-step objective and time to FILE.svg ('-': stdout)")(
      "no-branches", po::bool_switch(), "a tube: one track, its branches not followed (default: the whole tree)");
  add_engine_flag(flags);
  po::positional_options_description positional;
  positional.add("input", 1);
  po::variables_map vm;
  if (!parse("extend", argc, argv, flags, positional, vm, "INPUT --template tube|ridge --start X,Y,Z [flags]",
             {{"input", "INPUT"}}))
    return exit_ok;
  if (template_name != "tube" && template_name != "ridge")
    throw ffit::InvalidArgument("--template '" + template_name + "': extend tracks a tube or a ridge");
  const bool ridge = template_name == "ridge";
  options.engine = engine_of(vm);
  options.branches = !vm["no-branches"].as<bool>();
  const ffit::Vec3 start = parse_vec3(start_text, "--start");
  if (!direction_text.empty()) {
    const ffit::Vec3 d = parse_vec3(direction_text, "--direction");
    if (!(d.cwiseAbs().maxCoeff() > 0)) throw ffit::InvalidArgument("--direction must not be the zero vector");
    options.direction = d / d.cwiseAbs().maxCoeff();
  }
  options.estimator = ffit::estimator_from_string(estimator);
  if (!(options.gate >= 0) || !(options.step >= 0))
    throw ffit::InvalidArgument("--gate and --step must not be negative");
  if (max_steps < 1 || max_steps > 100000) throw ffit::InvalidArgument("--max-steps must be in [1, 100000]");
  options.max_steps = static_cast<int>(max_steps);
  if (!roi_text.empty()) ffit::Roi::parse(roi_text, "--roi");
  check_paths({{"INPUT", input}},
              {{"--json", json_path}, {"--steps-csv", csv_path}, {"--mesh", mesh_path}, {"--plot", plot_path}});
  if (!mesh_path.empty()) ffit::check_geometry_ending(mesh_path); // before any work
  const ffit::Geometry whole = ffit::read_geometry(input, read_options);
  const ffit::Geometry region = select(whole, input, roi_text);
  // a start or a step far beyond the data is named as the flag it is, at any magnitude
  {
    ffit::Vec3 lo = ffit::Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const ffit::Point& p : region.points) lo = lo.cwiseMin(ffit::to_eigen(p)), hi = hi.cwiseMax(ffit::to_eigen(p));
    const double extent = ffit::safe_distance(hi, lo);
    const double off = ffit::safe_distance(start.cwiseMax(lo).cwiseMin(hi), start); // (to the data's bounding box)
    char text[240];
    if (!(off <= 1000 * extent)) { // (nearer, the library's check says how many spacings off the data it lies)
      std::snprintf(text, sizeof text,
                    "--start %s: the start point lies %.3g from the bounding box of INPUT '%s', whose points span "
                    "%.3g: not on the data",
                    start_text.c_str(), off, input.c_str(), extent);
      throw ffit::InvalidArgument(text);
    }
    if (!(options.step <= 10 * extent)) {
      std::snprintf(
          text, sizeof text,
          "--step %s: longer than ten times the extent of INPUT's points (%.3g): no step of it lands on the data",
          ffit::message_number(options.step).c_str(), extent);
      throw ffit::InvalidArgument(text);
    }
  }
  options.progress = [&](const ffit::TrackStep& s, int count) {
    std::fprintf(stderr, "step %d/..., objective %.6g, %.2f ms\n", count, s.objective, 1e3 * s.time_s);
  };
  const ffit::Track track = ridge ? ffit::track_ridge(region.points, start, options, input)
                                  : ffit::track_tube(region.points, start, options, input);
  json report = json::parse(ffit::track_report(track, options.estimator));
  report["region"] = describe(input, region);
  report["input"] = input_json(input, whole);
  // (at the edge of what the search does: the tree may hold more branches than it followed)
  if (!track.branches.empty()) {
    if (track.branch_limit)
      std::fprintf(stderr, "warning: branch_limit: the tree's search stopped at %zu branches; the tree may hold more\n",
                   ffit::kMaxTreeBranches);
  }
  check_finite(report, "");
  // the outputs are made before any is written, so that a failure leaves none behind
  std::string csv_text, plot_text;
  if (!csv_path.empty()) {
    std::ostringstream csv;
    const ffit::TemplateKind& kind = ffit::template_kind(track.type);
    const bool with_normal = kind.fitted_in_region(); // a type with a base patch (a ridge) reports its normal
    csv << "index,x,y,z,axis_x,axis_y,axis_z" << (with_normal ? ",normal_x,normal_y,normal_z" : "");
    for (const ffit::ParameterSpec& p : kind.intrinsics()) csv << ',' << p.name;
    const bool tube = track.type == ffit::TemplateType::tube;
    if (tube) csv << ",radius,section_axis_x,section_axis_y,section_axis_z";
    csv << ",objective,iterations,prediction_error,points,time_ms\n";
    csv.precision(10);
    for (const ffit::TrackStep& s : track.steps) {
      csv << s.index << ',' << s.center.x() << ',' << s.center.y() << ',' << s.center.z() << ',' << s.axis.x() << ','
          << s.axis.y() << ',' << s.axis.z() << ',';
      if (with_normal) csv << s.normal().x() << ',' << s.normal().y() << ',' << s.normal().z() << ',';
      for (std::size_t k = 0; k < kind.intrinsics().size(); ++k)
        csv << (k ? "," : "") << s.value(kind.intrinsics()[k].name);
      if (tube)
        csv << ',' << s.value("radius") << ',' << s.normal().x() << ',' << s.normal().y() << ',' << s.normal().z();
      csv << ',' << s.objective << ',' << s.iterations << ',' << s.prediction_error << ',' << s.points << ','
          << 1e3 * s.time_s << '\n';
    }
    csv_text = csv.str();
  }
  if (!plot_path.empty()) plot_text = ffit::steps_svg(track, input);
  ffit::Geometry swept;
  if (!mesh_path.empty() && track.steps.size() >= (track.closed ? 3u : 2u)) // (in a frame of the track)
    swept = ffit::to_geometry(ffit::swept_surface(track));
  Outputs out;
  if (!csv_path.empty()) ffit::write_text_file(out.files(), csv_path, csv_text);
  if (!plot_path.empty()) ffit::write_text_file(out.files(), plot_path, plot_text);
  if (!swept.points.empty()) ffit::write_geometry(out.files(), mesh_path, swept);
  out.report(report, json_path);
  out.commit();
  if (track.steps.size() < 2) {
    std::cerr << ffit::one_line(
                     "ffit extend: tracked " + plural(track.steps.size(), "step") +
                     " only (stopped: " + ffit::to_string(track.stopped_because) +
                     (track.stopped_back == ffit::TrackStop::none ? "" : " / " + ffit::to_string(track.stopped_back)) +
                     (track.stop_detail.empty() ? "" : ": " + track.stop_detail) + "); a track needs at least 2" +
                     (mesh_path.empty() ? "" : ", so no --mesh written"))
              << "\n";
    return exit_failed;
  }
  // where a track stopped short of its data's end, why (the check a step failed)
  for (const auto& [stop, detail, way] : {std::tuple{track.stopped_because, track.stop_detail, "ahead"},
                                          std::tuple{track.stopped_back, track.stop_detail_back, "back"}})
    if (stop == ffit::TrackStop::gate && !detail.empty())
      std::cerr << ffit::one_line(std::string("ffit extend: stopped ") + way + " at the gate: " + detail) << "\n";
  return exit_ok;
}

// ---- deform ------------------------------------------------------------------------------------

// Refuses a report whose feature lies far outside the scan it edits (a center a hundred times the
// scan's extent from it, a size a hundred times that extent: an edited report, a unit mix-up),
// which no edit of the scan could follow.
void check_within_scan(const ffit::cli::FittedFeature& feature, const ffit::Geometry& scan, const std::string& fit_path,
                       const std::string& input) {
  ffit::Vec3 lo = ffit::Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const ffit::Point& p : scan.points) lo = lo.cwiseMin(ffit::to_eigen(p)), hi = hi.cwiseMax(ffit::to_eigen(p));
  const ffit::Vec3 mid = 0.5 * lo + 0.5 * hi;
  const double extent = ffit::safe_distance(hi, lo), reach = 100 * std::max(extent, 1e-300);
  const auto check = [&](const ffit::FeatureTemplate& t, const std::string& what) {
    const ffit::Vec3 c = t.pose().center;
    const double off = ffit::safe_distance(c, mid);
    char text[320];
    if (!(off <= reach)) {
      std::snprintf(text, sizeof text,
                    "%s's center (%.4g, %.4g, %.4g) lies %.3g from INPUT '%s', whose points span %.3g: far outside the "
                    "scan (an edited report, or another scan's?)",
                    what.c_str(), c.x(), c.y(), c.z(), off, input.c_str(), extent);
      throw ffit::InvalidInput(fit_path, text);
    }
    const std::vector<std::string> names = t.parameter_names();
    const Eigen::VectorXd q = t.parameters();
    for (std::size_t i = 0; i < t.kind().intrinsics().size(); ++i) {
      const double v = q[6 + static_cast<Eigen::Index>(i)];
      if (std::abs(v) <= reach) continue;
      std::snprintf(text, sizeof text,
                    "%s's %s %.4g is beyond a hundred times the extent of INPUT '%s' (%.3g): far larger than the scan "
                    "(an edited report?)",
                    what.c_str(), names[6 + i].c_str(), v, input.c_str(), extent);
      throw ffit::InvalidInput(fit_path, text);
    }
  };
  if (!feature.is_track) return check(*feature.single, "the " + feature.single->name());
  for (const ffit::TrackStep& step : feature.track.steps) check(*step.instance, "step " + std::to_string(step.index));
}

int run_deform(int argc, char** argv) {
  std::string input, fit_path, out_path, json_path;
  std::vector<std::string> scales, waves;
  bool other_input = false;
  po::options_description flags("flags");
  flags.add_options()("input", po::value(&input), "the scan to edit (point set or mesh)")(
      "fit", po::value(&fit_path)->required(), "FIT.json: the report of 'ffit fit', 'recognize' or 'extend' on INPUT")(
      "scale", po::value(&scales)->composing(),
      "NAME=FACTOR: multiply a parameter (radius, height, radius_u, radius_v, half_width, depth)")(
      "wave", po::value(&waves)->composing(),
      "AMPLITUDE,WAVELENGTH: displace a tube's path sideways by a sine of its arc length")(
      "straighten", po::bool_switch(), "unroll a tube's path into a straight line of the same length")(
      "out", po::value(&out_path)->required(), "the edited scan (.ply, .off or .xyz; a mesh keeps its faces)")(
      "json", po::value(&json_path)->default_value("-"), "write the report to FILE ('-': stdout)")(
      "allow-other-input", po::bool_switch(&other_input), "edit INPUT even if the report was made from another scan");
  po::positional_options_description positional;
  positional.add("input", 1);
  // the edits in the order given: from the parsed options, not the variables map
  po::parsed_options parsed(&flags);
  po::variables_map vm;
  if (!parse("deform", argc, argv, flags, positional, vm,
             "INPUT --fit FIT.json (--scale NAME=FACTOR | --wave A,L | --straighten)... --out FILE",
             {{"input", "INPUT"}}, &parsed))
    return exit_ok;
  std::vector<ffit::Edit> edits;
  json edit_list = json::array();
  std::string edit_flags; // (the edits as given, to name them in a message)
  for (const po::option& o : parsed.options) {
    if (o.string_key == "scale") {
      const std::string& text = o.value.at(0);
      const std::size_t eq = text.find('=');
      if (eq == std::string::npos || eq == 0)
        throw ffit::InvalidArgument("--scale '" + text + "': expected NAME=FACTOR");
      const double factor = parse_numbers(text.substr(eq + 1), "--scale " + text.substr(0, eq), 1, "FACTOR")[0];
      if (!(factor > 0)) throw ffit::InvalidArgument("--scale '" + text + "': the factor must be positive");
      edits.push_back(ffit::Edit::scale(text.substr(0, eq), factor));
      edit_list.push_back({{"scale", text.substr(0, eq)}, {"factor", factor}});
      edit_flags += (edit_flags.empty() ? "" : " ") + std::string("--scale ") + text;
    } else if (o.string_key == "wave") {
      const std::vector<double> v = parse_numbers(o.value.at(0), "--wave", 2, "AMPLITUDE,WAVELENGTH");
      if (!(v[1] > 0)) throw ffit::InvalidArgument("--wave '" + o.value.at(0) + "': the wavelength must be positive");
      edits.push_back(ffit::Edit::wave(v[0], v[1]));
      edit_list.push_back({{"wave", {{"amplitude", v[0]}, {"wavelength", v[1]}}}});
      edit_flags += (edit_flags.empty() ? "" : " ") + std::string("--wave ") + o.value.at(0);
    } else if (o.string_key == "straighten") {
      edits.push_back(ffit::Edit::straighten());
      edit_list.push_back("straighten");
      edit_flags += (edit_flags.empty() ? "" : " ") + std::string("--straighten");
    }
  }
  if (edits.empty()) throw ffit::InvalidArgument("no edit given: --scale NAME=FACTOR, --wave A,L or --straighten");

  check_paths({{"INPUT", input}, {"--fit", fit_path}}, {{"--out", out_path}, {"--json", json_path}});
  ffit::check_geometry_ending(out_path); // before any work
  const auto t0 = std::chrono::steady_clock::now();
  const ffit::cli::FittedFeature feature = ffit::cli::read_fit(fit_path);
  ffit::Geometry geometry = ffit::read_geometry(input, read_options);
  if (!feature.found)
    throw ffit::InvalidInput(fit_path,
                             "is the report of a fit that found no such feature (found: false): nothing to edit");
  // the report says what it was made from: another scan would be edited by a feature it lacks
  if (!other_input && feature.source.fingerprint.empty())
    throw ffit::InvalidInput(fit_path,
                             "does not say which scan it was made from (no 'input': a report of an older ffit?); "
                             "give --allow-other-input to edit INPUT with it anyway");
  if (!other_input && feature.source.fingerprint != ffit::fingerprint(geometry))
    throw ffit::InvalidInput(
        fit_path, "was made from '" + feature.source.file + "' (" + plural(feature.source.points, "point") +
                      "), not from INPUT '" + input + "' (" + plural(geometry.points.size(), "point") +
                      ", another scan); give the report of a fit to it, or --allow-other-input to edit it anyway");
  check_within_scan(feature, geometry, fit_path, input);
  // (the library edits in a frame of the scan where its magnitude would overflow a square: frame.h)
  std::vector<ffit::Vec3> points, normals;
  for (const ffit::Point& p : geometry.points) points.push_back(ffit::to_eigen(p));
  if (geometry.has_normals())
    for (const ffit::Vector& n : geometry.normals) normals.push_back(ffit::to_eigen(n));
  std::vector<ffit::Vec3> moved;
  try {
    if (feature.is_track) {
      moved = ffit::deform(points, feature.track, edits, {}, normals);
    } else {
      ffit::DeformOptions options;
      options.resolution = feature.spacing; // (a width below the region's spacing is refused)
      moved = ffit::deform(points, *feature.single, edits, options);
    }
  } catch (const ffit::InvalidEdit& e) { // an edit that cannot be made: named by its flags
    throw ffit::InvalidArgument(edit_flags + ": " + e.what());
  } catch (const ffit::InvalidArgument& e) { // any other problem is the report's
    const std::string what = e.what();
    throw ffit::InvalidInput(fit_path, what.rfind("deform: ", 0) == 0 ? what.substr(8) : what);
  }
  // moved: by more than the data's precision (16 units in the last place of its largest
  // coordinate: a point taken apart into an edit's coordinates and rebuilt moves by its round-off)
  double magnitude = 0;
  for (const ffit::Vec3& p : points) magnitude = std::max(magnitude, p.cwiseAbs().maxCoeff());
  const double precision = 16 * std::numeric_limits<double>::epsilon() * magnitude;
  std::size_t count = 0;
  double largest = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!moved[i].allFinite())
      throw ffit::InvalidArgument("the edits move point " + std::to_string(i) + " of " + input +
                                  " beyond the numbers a double holds; nothing written");
    const double d = ffit::safe_distance(moved[i], points[i]);
    if (!(d > precision)) continue; // (the point as it was, not its round trip through the frame)
    ++count;
    largest = std::max(largest, d);
    geometry.points[i] = ffit::to_point(moved[i]);
  }
  // a mesh's normals follow its moved faces; a point set's file normals no longer hold
  if (geometry.is_mesh())
    geometry.normals = ffit::vertex_normals(geometry.points, geometry.faces);
  else
    geometry.normals.clear();
  json report = {{"input", describe(input, geometry)},
                 {"fit", fit_path},
                 {"template", ffit::to_string(feature.is_track ? feature.track.type : feature.single->type())},
                 {"edits", edit_list},
                 {"moved", count},
                 {"largest_move", largest},
                 {"precision", precision},
                 {"out", out_path},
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
  long long points = static_cast<long long>(options.points), seed = options.seed;
  po::options_description flags("flags");
  flags.add_options()("mesh", po::value(&mesh_path), "the surface to sample (a triangle mesh)")(
      "out", po::value(&out_path)->required(), "the scan to write (.xyz, .ply or .off)")(
      "points", po::value(&points)->default_value(points), "samples drawn by area (1 to --max-points)")(
      "noise", po::value(&options.noise)->default_value(0),
      "Gaussian noise along the normal (standard deviation, data units)")(
      "outliers", po::value(&options.outlier_fraction)->default_value(0),
      "extra uniform outliers, as a fraction of --points (0 to 10)")("seed", po::value(&seed)->default_value(seed),
                                                                     "random seed (0 to 4294967295)");
  po::positional_options_description positional;
  positional.add("mesh", 1);
  po::variables_map vm;
  if (!parse("sample", argc, argv, flags, positional, vm, "MESH --out FILE [flags]", {{"mesh", "MESH"}}))
    return exit_ok;
  if (!(options.noise >= 0) || !(options.outlier_fraction >= 0) || options.outlier_fraction > 10)
    throw ffit::InvalidArgument("--noise must be >= 0 and --outliers in [0, 10]");
  options.points = static_cast<std::size_t>(bounded(vm, "points", 1, static_cast<long long>(read_options.max_points)));
  options.seed = static_cast<unsigned>(bounded(vm, "seed", 0, 4294967295LL));
  if (static_cast<double>(options.points) * (1 + options.outlier_fraction) >
      static_cast<double>(read_options.max_points))
    throw ffit::InvalidArgument("--points with --outliers make more than the limit of " +
                                std::to_string(read_options.max_points) + " points (--max-points)");
  check_paths({{"MESH", mesh_path}}, {{"--out", out_path}});
  ffit::check_geometry_ending(out_path);
  const ffit::Geometry mesh = ffit::read_geometry(mesh_path, read_options);
  if (!mesh.is_mesh()) throw ffit::InvalidInput(mesh_path, "has no faces to sample");
  if (!ffit::has_area(mesh)) throw ffit::InvalidInput(mesh_path, "has no face with an area to sample");
  // (the library samples in a frame of the mesh where its magnitude would overflow an area)
  ffit::Geometry scan;
  try {
    scan = ffit::sample_surface(mesh, options); // a soup: Klein bottles and non-manifold meshes too
  } catch (const ffit::InvalidArgument& e) {    // (faces of areas below what a double holds)
    throw ffit::InvalidInput(mesh_path, std::string("cannot be sampled: ") + e.what());
  }
  for (const ffit::Point& p : scan.points)
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw ffit::InvalidArgument("--noise " + std::to_string(options.noise) +
                                  " moves points beyond the numbers a double holds");
  Outputs out;
  ffit::write_geometry(out.files(), out_path, scan);
  out.commit();
  return exit_ok;
}

} // namespace

// Ctrl-C (SIGINT) or SIGTERM: the work stops at its next step and nothing is written (exit 130);
// a second signal ends the process at once (still without touching any output's target). The
// handler interrupts system calls (no SA_RESTART), so that a read from a pipe without a writer
// stops too.
extern "C" void on_stop_signal(int) {
  ffit::request_stop();
  struct sigaction plain {};
  plain.sa_handler = SIG_DFL;
  sigaction(SIGINT, &plain, nullptr);
  sigaction(SIGTERM, &plain, nullptr);
}

int main(int argc, char** argv) {
  struct sigaction stop {};
  stop.sa_handler = on_stop_signal;
  sigemptyset(&stop.sa_mask);
  stop.sa_flags = 0; // no SA_RESTART
  sigaction(SIGINT, &stop, nullptr);
  sigaction(SIGTERM, &stop, nullptr);
  // a closed pipe or a file over the size limit is a failed write (with its reason), not a
  // silent death that leaves a temporary file behind
  std::signal(SIGPIPE, SIG_IGN);
  std::signal(SIGXFSZ, SIG_IGN);
#if defined(__GLIBC__)
  // A fit allocates and frees buffers of a megabyte or so many times (Jacobians, meshes, trees):
  // glibc gave each back to the kernel and faulted its pages in again at the next one (on the
  // 8,000-point XYZ scan 4,200 page faults, 1,800 like this, 7% of the process's time). The tool is
  // its own process: what it frees stays with it.
  // (32 MiB: glibc up to 2.34 refuses more on 64 bits; without it the trim threshold alone would
  // freeze the mmap threshold at its 128 KiB start, worse than glibc's own adjustment)
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1) mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
  if (argc < 2) {
    std::cerr << "ffit: error: no command given (usage: ffit COMMAND [ARGS]; 'ffit --help' lists the commands)\n";
    return exit_bad_input;
  }
  const std::string command = argv[1];
  const auto interrupted = [&] {
    std::cerr << "ffit " << command << ": interrupted; no output written\n";
    return exit_interrupted;
  };
  try {
    int status = -1;
    if (command == "--help" || command == "-h" || command == "help") {
      std::cout << usage_text << region_type_names(", ") << ".\n";
      status = exit_ok;
    } else if (command == "--version") {
      std::cout << "ffit " << FFIT_VERSION_STRING << "\n";
      status = exit_ok;
    } else if (command == "distance") { // the command's own flags start after its name
      status = run_distance(argc - 1, argv + 1);
    } else if (command == "sample") {
      status = run_sample(argc - 1, argv + 1);
    } else if (command == "fit") {
      status = run_fit(argc - 1, argv + 1);
    } else if (command == "recognize") {
      status = run_recognize(argc - 1, argv + 1);
    } else if (command == "extend") {
      status = run_extend(argc - 1, argv + 1);
    } else if (command == "deform") {
      status = run_deform(argc - 1, argv + 1);
    } else {
      std::cerr << "ffit: error: unknown command '" << ffit::one_line(command) << "' (try 'ffit --help')\n";
      return exit_bad_input;
    }
    // what went to std::cout (--help, --version) must have arrived (reports are written and checked by OutputFiles)
    std::cout.flush();
    if (!std::cout) {
      std::cerr << "ffit " << ffit::one_line(command) << ": error: stdout: writing failed\n";
      return exit_failed;
    }
    return status;
  } catch (const ffit::Interrupted&) {
    return interrupted();
  } catch (const po::error& e) {
    std::cerr << "ffit " << command << ": error: " << ffit::one_line(e.what()) << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidInput& e) {
    if (ffit::stop_requested()) return interrupted(); // a read cut short by the signal
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidArgument& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::IOError& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_failed;
  } catch (const Overflow& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_failed;
  } catch (const std::exception& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": internal error: " << ffit::one_line(e.what()) << "\n";
    return exit_failed;
  }
}
