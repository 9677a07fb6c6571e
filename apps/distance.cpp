// ffit distance: M(A, B) both ways, the Hausdorff distance and sigma of two inputs (ffit::compare).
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

} // namespace ffit::tool
