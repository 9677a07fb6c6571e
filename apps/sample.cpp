// ffit sample: a synthetic scan of a mesh.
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

} // namespace ffit::tool
