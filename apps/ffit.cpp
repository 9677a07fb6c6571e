// ffit: the command-line tool (INTERFACE.md). A thin layer over the library: parse the flags
// (Boost.Program_options), call the library, write the JSON report (nlohmann-json).
// Exit status: 0 done, 1 the work ran but failed, 2 bad usage or bad input.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/distance/distance.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/templates/shapes.h"

namespace po = boost::program_options;
using nlohmann::json;

namespace {

constexpr int exit_ok = 0;
constexpr int exit_failed = 1;
constexpr int exit_bad_input = 2;

const char* const usage_text =
    "usage: ffit COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  distance A B [--roi ...] [--json FILE]\n"
    "      mean directed Hausdorff distances both ways, Hausdorff distance, sigma of A to B\n"
    "  sample MESH --out FILE [--points N] [--noise S] [--outliers F] [--seed K]\n"
    "      a synthetic scan: points drawn by area over a mesh, with seeded noise and outliers\n"
    "\n"
    "Run 'ffit COMMAND --help' for the flags of a command.\n";

// Writes the report to FILE, or to stdout for "-" (the default).
void write_report(const json& report, const std::string& target) {
  const std::string text = report.dump(2) + "\n";
  if (target.empty() || target == "-") {
    std::cout << text << std::flush;
  } else {
    ffit::write_text_file(target, text);
  }
}

// Parses a command's flags; returns false if --help was asked (and printed).
bool parse(const std::string& command, int argc, char** argv, po::options_description& flags,
           const po::positional_options_description& positional, po::variables_map& vm,
           const std::string& synopsis) {
  flags.add_options()("help,h", "show this help");
  po::store(po::command_line_parser(argc, argv).options(flags).positional(positional).run(), vm);
  if (vm.count("help")) {
    std::cout << "usage: ffit " << command << " " << synopsis << "\n\n" << flags;
    return false;
  }
  po::notify(vm);
  return true;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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

  const auto start = std::chrono::steady_clock::now();
  ffit::Geometry A = ffit::read_geometry(a_path);
  if (!roi_text.empty()) A = ffit::select_region(A, ffit::Roi::parse(roi_text), a_path);
  const ffit::Geometry B = ffit::read_geometry(b_path);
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
      {"time_s", seconds_since(start)}};
  write_report(report, json_path);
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
  const ffit::Geometry mesh = ffit::read_geometry(mesh_path);
  if (!mesh.is_mesh()) throw ffit::InvalidInput(mesh_path, "has no faces to sample");
  const ffit::Geometry scan = ffit::sample_surface(ffit::to_mesh(mesh), options);
  ffit::write_geometry(out_path, scan);
  return exit_ok;
}

} // namespace

int main(int argc, char** argv) {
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
    std::cerr << "ffit: error: unknown command '" << command << "' (try 'ffit --help')\n";
    return exit_bad_input;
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
