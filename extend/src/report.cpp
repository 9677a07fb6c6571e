// The JSON reports of fits, recognitions and tracks (INTERFACE.md), written and read back
// (nlohmann-json, this file alone): the `ffit` tool's, so that an application writes and reads
// the same.
#include "ffit/extend/report.h"
#include "ffit/extend/detect.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <streambuf>

#include <sys/stat.h>

#include <nlohmann/json.hpp>

#include "ffit/kernel/error.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace {

using nlohmann::json;

// A report's text served to the JSON parser 64 KiB at a time, a stop asked checked at each: the
// parser's own callback would do it per event, but nlohmann's parse with a callback scans an
// object's parent at each object's end, quadratic in a track's steps.
class StoppableText : public std::streambuf {
 public:
  explicit StoppableText(const std::string& text) : text_(text) {}

 protected:
  int_type underflow() override {
    if (served_ == text_.size()) return traits_type::eof();
    throw_if_stop_requested();
    char* begin = const_cast<char*>(text_.data()) + served_; // (read only: the get area is never written)
    served_ = std::min(text_.size(), served_ + (std::size_t{1} << 16));
    setg(begin, begin, const_cast<char*>(text_.data()) + served_);
    return traits_type::to_int_type(*begin);
  }

 private:
  const std::string& text_;
  std::size_t served_ = 0;
};

// ---- writing ----------------------------------------------------------------------------------

std::vector<double> to_array(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

// The parameters of a template with the names of docs/templates.md.
json params_json(const FeatureTemplate& t) {
  const Pose pose = t.pose();
  json p = {{"center", to_array(pose.center)}, {"normal", to_array(pose.normal())}, {"axis", to_array(pose.axis())}};
  const Eigen::VectorXd q = t.parameters();
  const std::vector<std::string> names = t.parameter_names();
  for (std::size_t i = 6; i < names.size(); ++i) p[names[i]] = q[static_cast<Eigen::Index>(i)];
  return p;
}

json patch_json(const FeatureTemplate& t) {
  const Patch* patch = t.base_patch();
  if (!patch) return nullptr;
  return {{"center", to_array(patch->center)},
          {"reference", to_array(patch->reference)},
          {"length_x", patch->length_x},
          {"length_y", patch->length_y}};
}

json score_json(const Score& s) {
  return {{"bic", s.bic},
          {"log_likelihood", s.log_likelihood},
          {"void_log_likelihood", s.void_log_likelihood},
          {"parameters", s.parameters},
          {"points", s.points},
          {"noise", s.noise},
          {"contamination", s.contamination}};
}

// INTERFACE.md's standard_errors: the pose's as a length and two angles (degrees), each intrinsic
// parameter's by name. An error the data cannot bound (a round bump's axis) is null.
json standard_errors_json(const FeatureTemplate& t, const StandardErrors& se) {
  const auto finite = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json j = {{"center", finite(se.center)}, {"normal", finite(se.normal)}, {"axis", finite(se.axis)}};
  const std::vector<std::string> names = t.parameter_names();
  for (std::size_t i = 6; i < names.size() && static_cast<Eigen::Index>(i - 6) < se.intrinsic.size(); ++i)
    j[names[i]] = finite(se.intrinsic[static_cast<Eigen::Index>(i - 6)]);
  return j;
}

json warnings_json(const std::vector<FitWarning>& warnings) {
  json j = json::array();
  for (const FitWarning& w : warnings) j.push_back({{"code", w.code}, {"message", w.message}});
  return j;
}

// The surface a feature sits on (docs/templates.md, "Bases"), at the feature's center: its type,
// center and normal; a curved one's curvatures k1, k2 (signed: > 0 bending towards the normal),
// the first principal direction (a world vector, and its angle from the axis in degrees), and a
// cylinder's or sphere's radius (a cylinder's axis: the second principal direction).
json base_json(const Base& base, const Pose& pose) {
  json j = {{"type", to_string(base.type)}, {"center", to_array(pose.center)}, {"normal", to_array(pose.normal())}};
  if (base.type == BaseType::plane) return j;
  const Vec3 d1 = std::cos(base.angle) * pose.axis() + std::sin(base.angle) * pose.v();
  j["k1"] = base.k1, j["k2"] = base.k2;
  j["direction"] = to_array(d1);
  j["angle"] = base.angle * 180 / M_PI;
  if (base.type == BaseType::cylinder)
    j["radius"] = 1 / std::abs(base.k1), j["cylinder_axis"] = to_array(pose.normal().cross(d1));
  if (base.type == BaseType::sphere) j["radius"] = 1 / std::abs(base.k1);
  return j;
}
json base_json(const FeatureTemplate& t) { return base_json(t.base, t.pose()); }

json fit_json(const FitResult& r) {
  json stages = json::array();
  for (const StageReport& s : r.stages)
    stages.push_back({{"name", s.name},
                      {"density", s.density},
                      {"points", s.points},
                      {"robust_scale", s.robust_scale},
                      {"lambda", s.lambda},
                      {"objective", s.objective},
                      {"iterations", s.iterations},
                      {"evaluations", s.evaluations},
                      {"status", to_string(s.status)},
                      {"time_s", s.time_s}});
  json j = {{"template", to_string(r.type)},
            {"params", params_json(*r.fitted)},
            {"patch", patch_json(*r.fitted)},
            {"start", params_json(*r.start)},
            {"direction", to_string(r.direction)},
            {"objective", r.objective},
            {"sigma", r.sigma},
            {"sigma_cap", r.robust_cap},
            {"plane_sigma", r.plane_sigma},
            {"mdhd", r.mdhd},
            {"mdhd_reverse", r.mdhd_reverse},
            {"void_distance", r.void_distance},
            {"iterations", r.iterations},
            {"evaluations", r.evaluations},
            {"converged", r.converged},
            // "no_feature": the region holds no such feature (found: false, and why)
            {"status", r.found || !r.converged ? to_string(r.status) : std::string("no_feature")},
            {"found", r.found},
            {"stages", stages},
            {"standard_errors", standard_errors_json(*r.fitted, r.standard_errors)},
            {"warnings", warnings_json(r.warnings)},
            {"base", base_json(*r.fitted)},
            {"support", r.support},
            {"bic", r.score.bic},
            {"evidence", score_json(r.score)},
            {"base_evidence", score_json(r.base_score)},
            {"time_s", r.time_s},
            // where the time went (each key ends in time_s: the reports of two runs compare without them)
            {"phases",
             {{"start_time_s", r.phases.start},
              {"stages_time_s", r.phases.stages},
              {"refine_time_s", r.phases.refine},
              {"measures_time_s", r.phases.measures},
              {"score_time_s", r.phases.score},
              {"errors_time_s", r.phases.errors}}}};
  if (!r.found) j["failure"] = r.failure;
  // a candidate that could no longer win: its sigma and mdhd_reverse from its own surface
  j["stopped_early"] = r.stopped_early;
  if (r.stopped_early) j["stop_bound"] = r.stop_bound;
  return j;
}

json track_json(const Track& track, Estimator estimator) {
  const auto vec = [](const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); };
  const auto step_json = [&](const TrackStep& s) {
    json step = {{"index", s.index}, {"center", vec(s.center)}, {"axis", vec(s.axis)}};
    // the instance's parameters by their names; its normal where it has a base (a ridge's), else
    // (a tube's) its section's mean radius and major axis (INTERFACE.md)
    if (s.instance->base_patch())
      step["normal"] = vec(s.normal());
    else
      step["radius"] = s.value("radius"), step["section_axis"] = vec(s.normal());
    for (const ParameterSpec& p : s.instance->kind().intrinsics()) step[p.name] = s.value(p.name);
    step["objective"] = s.objective;
    step["iterations"] = s.iterations;
    step["prediction_error"] = s.prediction_error;
    step["points"] = s.points;
    step["time_s"] = s.time_s;
    return step;
  };
  json steps = json::array();
  for (const TrackStep& s : track.steps) steps.push_back(step_json(s));
  json report = {{"template", to_string(track.type)},
                 {"estimator", to_string(estimator)},
                 {"steps", steps},
                 {"stopped_because", to_string(track.stopped_because)},
                 {"stopped_back", to_string(track.stopped_back)},
                 {"stop_detail", track.stop_detail},
                 {"stop_detail_back", track.stop_detail_back},
                 {"closed", track.closed},
                 {"length", track.length},
                 {"step", track.step},
                 {"gate", track.gate},
                 {"noise", track.noise},
                 {"time_s", track.time_s}};
  // a tree (INTERFACE.md): every branch (the first is `steps`) and where they meet
  if (!track.branches.empty()) {
    json branches = json::array(), junctions = json::array();
    for (const TrackBranch& b : track.branches) {
      json bs = json::array();
      for (const TrackStep& s : b.steps) bs.push_back(step_json(s));
      branches.push_back({{"id", b.id},
                          {"parent", b.parent < 0 ? json(nullptr) : json(b.parent)},
                          {"steps", bs},
                          {"stopped_because", to_string(b.stopped_because)},
                          {"stopped_inward", to_string(b.stopped_inward)},
                          {"stop_detail", b.stop_detail}});
    }
    for (const TrackJunction& j : track.junctions)
      junctions.push_back({{"center", vec(j.center)}, {"branches", j.branches}});
    report["branches"] = branches;
    report["junctions"] = junctions;
    report["branch_limit"] = track.branch_limit;
  }
  return report;
}

json recognition_json(const Recognition& rec) {
  json candidates = json::array();
  for (const FitResult& c : rec.candidates) candidates.push_back(fit_json(c));
  bool converged = true;
  for (const FitResult& c : rec.candidates) converged = converged && c.converged;
  const auto finite = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  return {{"type", to_string(rec.type)},
          {"candidates", candidates},
          {"plane_sigma", rec.plane_sigma},
          {"converged", converged},
          {"margin",
           {{"runner_up", finite(rec.margin.runner_up)},
            {"runner_up_type", to_string(rec.margin.runner_up_type)},
            {"none", rec.margin.none}}},
          {"ambiguous", rec.ambiguous},
          {"warnings", warnings_json(rec.warnings)},
          {"none", score_json(rec.none)},
          {"none_base", base_json(rec.none_base, rec.none_pose)},
          {"time_s", rec.time_s},
          {"nulls_time_s", rec.nulls_s}};
}

json roi_json(const Roi& roi) {
  char text[200];
  if (roi.kind == Roi::Kind::sphere)
    std::snprintf(text, sizeof text, "sphere:%.17g,%.17g,%.17g,%.17g", roi.center.x(), roi.center.y(), roi.center.z(),
                  roi.radius);
  else if (roi.kind == Roi::Kind::box)
    std::snprintf(text, sizeof text, "box:%.17g,%.17g,%.17g,%.17g,%.17g,%.17g", roi.min.x(), roi.min.y(), roi.min.z(),
                  roi.max.x(), roi.max.y(), roi.max.z());
  else
    std::snprintf(text, sizeof text, "all");
  return text;
}

json detection_json(const Detection& d) {
  json features = json::array();
  for (const DetectedFeature& f : d.features) {
    json j = fit_json(f.fit);
    const auto finite = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
    j["id"] = f.id;
    j["type"] = to_string(f.type);
    j["region"] = roi_json(f.region);
    j["seed"] = f.seed;
    j["labelled"] = f.labelled;
    j["margin"] = {{"runner_up", finite(f.margin.runner_up)},
                   {"runner_up_type", to_string(f.margin.runner_up_type)},
                   {"none", f.margin.none}};
    j["ambiguous"] = f.ambiguous;
    json pieces = json::array();
    for (std::size_t k = 0; k < f.pieces.size(); ++k) {
      json piece = fit_json(f.pieces[k]);
      piece["region"] = roi_json(f.piece_regions[k]);
      pieces.push_back(std::move(piece));
    }
    j["pieces"] = std::move(pieces);
    j["continued"] = f.continued;
    features.push_back(std::move(j));
  }
  json candidates = json::array();
  for (const DetectCandidate& c : d.candidates)
    candidates.push_back({{"region", roi_json(c.region)},
                          {"seed", c.seed},
                          {"points", c.points},
                          {"scale", c.scale},
                          {"outcome", c.outcome},
                          {"feature", c.feature}});
  return {
      {"features", features},
      {"unexplained", d.unexplained},
      {"candidates", candidates},
      {"screened", d.screened},
      {"spacing", d.spacing},
      {"scales", d.scales},
      {"labelled_points", d.labels.size() - static_cast<std::size_t>(std::count(d.labels.begin(), d.labels.end(), -1))},
      {"time_s", d.time_s}};
}

// ---- reading ----------------------------------------------------------------------------------

Vec3 json_vec3(const json& j, const std::string& key, const std::string& path) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3)
    throw InvalidInput(path, "has no three-number '" + key + "'");
  Vec3 v;
  for (int k = 0; k < 3; ++k) {
    if (!j[key][static_cast<std::size_t>(k)].is_number())
      throw InvalidInput(path, "'" + key + "' holds something that is not a number");
    v[k] = j[key][static_cast<std::size_t>(k)].get<double>();
  }
  if (!v.allFinite()) throw InvalidInput(path, "'" + key + "' is not finite");
  return v;
}

double json_number(const json& j, const std::string& key, const std::string& path) {
  if (!j.contains(key) || !j[key].is_number()) throw InvalidInput(path, "has no number '" + key + "'");
  const double x = j[key].get<double>();
  if (!std::isfinite(x)) throw InvalidInput(path, "'" + key + "' is not finite");
  return x;
}

std::string dumped(const json& j) {
  check_finite(j);
  return j.dump(2, ' ', false, json::error_handler_t::replace);
}

} // namespace

std::string fit_report(const FitResult& fit) { return dumped(fit_json(fit)); }
std::string recognition_report(const Recognition& recognition) { return dumped(recognition_json(recognition)); }
std::string track_report(const Track& track, Estimator estimator) { return dumped(track_json(track, estimator)); }
std::string detection_report(const Detection& detection) { return dumped(detection_json(detection)); }

FittedFeature read_report(const std::string& path) {
  // read once (a named pipe too), at most what a report of the longest track takes; a file known
  // to be larger is refused from its size, before a byte of it is read
  constexpr std::size_t most = std::size_t{256} << 20;
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && static_cast<std::uintmax_t>(st.st_size) > most)
    throw InvalidInput(path, "holds " + std::to_string(static_cast<std::uintmax_t>(st.st_size) >> 20) +
                                 " MB, more than 256 MB: not a report of ffit");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InvalidInput(path, std::string("cannot be opened (") + std::strerror(errno) + ")");
  std::string text;
  char chunk[1 << 16];
  while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (text.size() > most) throw InvalidInput(path, "holds more than 256 MB: not a report of ffit");
    throw_if_stop_requested();
  }
  return parse_report(text, path);
}

FittedFeature parse_report(const std::string& text, const std::string& path) {
  json r;
  try {
    StoppableText served(text);
    std::istream in(&served);
    r = json::parse(in);
  } catch (const json::exception&) {
    throw InvalidInput(path, "is not a JSON report of 'ffit fit', 'recognize' or 'extend'");
  }
  if (!r.is_object()) throw InvalidInput(path, "is not a JSON report of 'ffit fit', 'recognize' or 'extend'");
  // the region's point spacing, where the report gives it (the tool's reports of fits)
  double spacing = 0;
  if (r.contains("region") && r["region"].is_object() && r["region"].contains("spacing") &&
      r["region"]["spacing"].is_number())
    spacing = r["region"]["spacing"].get<double>();
  if (!std::isfinite(spacing) || spacing < 0) throw InvalidInput(path, "'region.spacing' is not a length");
  FittedFeature::Source source;
  if (r.contains("input")) {
    const json& in = r["input"];
    if (!in.is_object() || !in.contains("fingerprint") || !in["fingerprint"].is_string() || !in.contains("points") ||
        !in["points"].is_number_unsigned())
      throw InvalidInput(path, "'input' does not say which scan the report was made from (file, points, fingerprint)");
    source.fingerprint = in["fingerprint"].get<std::string>();
    source.points = in["points"].get<std::size_t>();
    source.file = in.contains("file") && in["file"].is_string() ? in["file"].get<std::string>() : std::string("?");
  }
  if (r.contains("candidates") && r.contains("type") && r["type"].is_string()) { // recognize: the chosen candidate
    const std::string type = r["type"].get<std::string>();
    json chosen;
    if (!r["candidates"].is_array()) throw InvalidInput(path, "'candidates' is not a list");
    for (const json& c : r["candidates"])
      if (c.is_object() && c.contains("template") && c["template"].is_string() &&
          c["template"].get<std::string>() == type)
        chosen = c;
    if (chosen.is_null()) throw InvalidInput(path, "recognized '" + type + "': no feature to deform");
    r = chosen;
  }
  if (!r.contains("template") || !r["template"].is_string()) throw InvalidInput(path, "has no 'template'");
  if (r.contains("found") && !r["found"].is_boolean()) throw InvalidInput(path, "'found' is not true or false");
  const bool found = r.value("found", true);
  const std::string type = r["template"].get<std::string>();
  TemplateType t;
  try {
    t = template_type_from_string(type);
  } catch (const InvalidArgument&) {
    throw InvalidInput(path, "names an unknown template '" + type + "'");
  }
  FittedFeature f;
  f.source = source;
  f.found = found;
  f.spacing = spacing;
  if (r.contains("steps")) {
    if (!r["steps"].is_array()) throw InvalidInput(path, "'steps' is not a list");
    if (r["steps"].size() > max_report_steps)
      throw InvalidInput(path, "holds " + std::to_string(r["steps"].size()) +
                                   " steps, more than a track of ffit holds (" + std::to_string(max_report_steps) +
                                   ": 100,000 each way of its start)");
    if (r.contains("closed") && !r["closed"].is_boolean()) throw InvalidInput(path, "'closed' is not true or false");
    f.is_track = true;
    f.track.type = t;
    f.track.closed = r.value("closed", false);
    // each step's instance: its pose (a normal where its type has a base, a ridge's), its
    // intrinsics by name, each checked against its role
    const TemplateKind& kind = template_kind(t);
    const std::vector<ParameterSpec>& specs = kind.intrinsics();
    const double step_length =
        r.contains("step") && r["step"].is_number() && r["step"].get<double>() > 0 ? r["step"].get<double>() : 1.0;
    for (const json& s : r["steps"]) {
      TrackStep step;
      step.index = static_cast<int>(f.track.steps.size());
      step.center = json_vec3(s, "center", path);
      step.axis = json_vec3(s, "axis", path);
      if (!(step.axis.norm() > 0)) throw InvalidInput(path, "a step's 'axis' is zero");
      step.axis.normalize();
      // a ridge's normal, a tube's section axis (an older report of a round tube has none)
      const bool with_normal = kind.fitted_in_region();
      const Vec3 normal = with_normal                  ? json_vec3(s, "normal", path)
                          : s.contains("section_axis") ? json_vec3(s, "section_axis", path)
                                                       : any_perpendicular(step.axis);
      if (!(normal.cross(step.axis).norm() > 1e-9 * normal.norm()))
        throw InvalidInput(path, std::string("a step's '") + (with_normal ? "normal" : "section_axis") +
                                     "' and 'axis' do not make a frame");
      Eigen::VectorXd q(static_cast<Eigen::Index>(specs.size()));
      for (std::size_t i = 0; i < specs.size(); ++i) {
        // a parameter a report written before it lacks, where the report holds the alias that
        // scales it (a tube's semi-axes: its "radius"): the alias's value
        std::string key = specs[i].name;
        if (!s.contains(key))
          for (const auto& [alias, members] : kind.scale_aliases())
            if (s.contains(alias) && std::find(members.begin(), members.end(), key) != members.end()) key = alias;
        q[static_cast<Eigen::Index>(i)] = json_number(s, key, path);
        if (specs[i].role == ParameterRole::extent && !(q[static_cast<Eigen::Index>(i)] > 0))
          throw InvalidInput(path, "a step's " + specs[i].name + " is not positive");
      }
      const Vec3 n = (normal - normal.dot(step.axis) * step.axis).normalized();
      Patch strip;
      strip.center = step.center, strip.reference = step.axis, strip.length_x = step_length;
      strip.length_y = 4 * (specs.empty() ? 1.0 : q.cwiseAbs().maxCoeff());
      step.instance = kind.make(Pose::from_axes(step.center, n, step.axis), q, strip);
      f.track.steps.push_back(step);
    }
    const std::vector<TrackStep>& st = f.track.steps;
    const std::size_t n = st.size();
    if (n < (f.track.closed ? 3u : 2u)) throw InvalidInput(path, "holds too few steps to deform along");
    // a path through the centers needs consecutive centers apart, and no step straight back
    for (std::size_t i = 0; i < n; ++i) {
      if (!f.track.closed && i + 1 >= n) break;
      if (!((st[(i + 1) % n].center - st[i].center).norm() > 0))
        throw InvalidInput(path, "holds two consecutive steps at the same center");
      if ((f.track.closed || (i >= 1 && i + 1 < n)) &&
          !((st[(i + 1) % n].center - st[(i + n - 1) % n].center).norm() > 0))
        throw InvalidInput(path, "holds a step that goes straight back to the one before");
    }
    return f;
  }
  if (!r.contains("params") || !r["params"].is_object()) throw InvalidInput(path, "has no 'params'");
  if (!r.contains("patch") || !r["patch"].is_object()) throw InvalidInput(path, "has no 'patch'");
  const json& p = r["params"];
  const json& q = r["patch"];
  const Vec3 normal = json_vec3(p, "normal", path), axis = json_vec3(p, "axis", path);
  if (!(normal.norm() > 0) || !(normal.normalized().cross(axis).norm() > 1e-9))
    throw InvalidInput(path, "'normal' and 'axis' do not make a frame");
  const Pose pose = Pose::from_axes(json_vec3(p, "center", path), normal.normalized(), axis);
  Patch patch;
  patch.center = json_vec3(q, "center", path);
  patch.reference = json_vec3(q, "reference", path);
  patch.length_x = json_number(q, "length_x", path);
  patch.length_y = json_number(q, "length_y", path);
  if (!(patch.length_x > 0) || !(patch.length_y > 0)) throw InvalidInput(path, "the patch's sides are not positive");
  // the intrinsics by name, each checked against its role
  const TemplateKind& kind = template_kind(t);
  if (!kind.fitted_in_region())
    throw InvalidInput(path,
                       "template '" + type + "' without steps: a " + type + " is deformed from its 'extend' report");
  const std::vector<ParameterSpec>& specs = kind.intrinsics();
  Eigen::VectorXd intrinsic(static_cast<Eigen::Index>(specs.size()));
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const double x =
        specs[i].if_absent && !p.contains(specs[i].name) ? *specs[i].if_absent : json_number(p, specs[i].name, path);
    if (specs[i].role == ParameterRole::extent && !(x > 0))
      throw InvalidInput(path, "'" + specs[i].name + "' is not positive");
    if (specs[i].role == ParameterRole::depth && !(x >= 0))
      throw InvalidInput(path, "'" + specs[i].name + "' is negative");
    intrinsic[static_cast<Eigen::Index>(i)] = x;
  }
  f.single = kind.make(pose, intrinsic, patch);
  // its base (a report without one, or with a plane: the paper's plane)
  if (r.contains("base") && r["base"].is_object() && r["base"].contains("type")) {
    const json& b = r["base"];
    if (!b["type"].is_string()) throw InvalidInput(path, "the base's 'type' is not a name");
    Base base;
    try {
      base.type = base_type_from_string(b["type"].get<std::string>());
    } catch (const InvalidArgument& e) {
      throw InvalidInput(path, e.what());
    }
    if (base.type != BaseType::plane) {
      base.k1 = json_number(b, "k1", path), base.k2 = json_number(b, "k2", path);
      base.angle = json_number(b, "angle", path) * M_PI / 180;
      const double most = 1 / std::min(patch.length_x, patch.length_y);
      if (!(std::abs(base.k1) <= most && std::abs(base.k2) <= most))
        throw InvalidInput(path,
                           "the base bends more than its patch allows (a radius of curvature below the patch's side)");
      Eigen::VectorXd q = f.single->parameters();
      f.single->base = base;
      Eigen::VectorXd with_base(q.size() + 3);
      with_base << q, base.k1, base.k2, base.angle;
      f.single->set_parameters(with_base);
    }
  }
  return f;
}

} // namespace ffit
