// ffit extend: a tube or a ridge tracked from a start (Algorithm 2), its steps, plot and swept surface.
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
#include "ffit/extend/extendable.h"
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
namespace {

// The type `--template` names, one of those the registry extends along a track. Any other name
// is refused, naming them ("a tube or a ridge").
TemplateType extendable_type(const std::string& name) {
  std::vector<std::string> names;
  for (const TemplateKind* k : template_kinds()) {
    if (!extendable_kind(k->type())) continue;
    if (k->name() == name) return k->type();
    names.insert(names.begin(), "a " + k->name());
  }
  std::string list;
  for (std::size_t i = 0; i < names.size(); ++i)
    list += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  throw InvalidArgument("--template '" + name + "': extend tracks " + list);
}

} // namespace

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
  const ffit::TemplateType type = extendable_type(template_name);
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
  const ffit::Track track = ffit::extend(type, region.points, start, options, input);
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
    // a type without one (a tube) has a section about its axis: its mean radius and major axis
    const bool section = !with_normal;
    if (section) csv << ",radius,section_axis_x,section_axis_y,section_axis_z";
    csv << ",objective,iterations,prediction_error,points,time_ms\n";
    csv.precision(10);
    for (const ffit::TrackStep& s : track.steps) {
      csv << s.index << ',' << s.center.x() << ',' << s.center.y() << ',' << s.center.z() << ',' << s.axis.x() << ','
          << s.axis.y() << ',' << s.axis.z() << ',';
      if (with_normal) csv << s.normal().x() << ',' << s.normal().y() << ',' << s.normal().z() << ',';
      for (std::size_t k = 0; k < kind.intrinsics().size(); ++k)
        csv << (k ? "," : "") << s.value(kind.intrinsics()[k].name);
      if (section)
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

} // namespace ffit::tool
