// The tool's shared parts (tool.h).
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
           const std::vector<std::pair<std::string, std::string>>& operands, po::parsed_options* parsed_out) {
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

// --base: auto (none: chosen by the criterion) or a base's name.
std::optional<ffit::BaseType> base_option(const std::string& name) {
  if (name == "auto") return std::nullopt;
  try {
    return ffit::base_type_from_string(name);
  } catch (const ffit::InvalidArgument&) {
    throw ffit::InvalidArgument("--base must be auto, plane, cylinder, sphere or quadric, not '" + name + "'");
  }
}

json region_json(const std::string& path, const ffit::Region& region, const ffit::RegionSampling* how) {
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
std::string region_type_names(const char* separator) {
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
      throw ffit::InvalidArgument("--types: " + item + "s are not fitted in a region" + " (" + item +
                                  "s are fitted by 'ffit extend')");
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

} // namespace ffit::tool
