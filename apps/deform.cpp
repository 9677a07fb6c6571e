// ffit deform: a scan edited through the parameters of a report of fit, recognize or extend.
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

} // namespace ffit::tool
