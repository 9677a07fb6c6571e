// Reading back the JSON reports of fit, recognize and extend (nlohmann-json), checking every value
// a deformation depends on.
#include "fit_report.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "ffit/kernel/error.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit::cli {
namespace {

using nlohmann::json;

ffit::Vec3 json_vec3(const json& j, const std::string& key, const std::string& path) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) throw ffit::InvalidInput(path, "has no three-number '" + key + "'");
  ffit::Vec3 v;
  for (int k = 0; k < 3; ++k) {
    if (!j[key][static_cast<std::size_t>(k)].is_number()) throw ffit::InvalidInput(path, "'" + key + "' holds something that is not a number");
    v[k] = j[key][static_cast<std::size_t>(k)].get<double>();
  }
  if (!v.allFinite()) throw ffit::InvalidInput(path, "'" + key + "' is not finite");
  return v;
}

double json_number(const json& j, const std::string& key, const std::string& path) {
  if (!j.contains(key) || !j[key].is_number()) throw ffit::InvalidInput(path, "has no number '" + key + "'");
  const double x = j[key].get<double>();
  if (!std::isfinite(x)) throw ffit::InvalidInput(path, "'" + key + "' is not finite");
  return x;
}

} // namespace

FittedFeature read_fit(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ffit::InvalidInput(path, std::string("cannot be opened (") + std::strerror(errno) + ")");
  // read once (a named pipe too), at most what a report of the longest track takes
  constexpr std::size_t most = std::size_t{256} << 20;
  std::string text;
  char chunk[1 << 16];
  while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (text.size() > most) throw ffit::InvalidInput(path, "holds more than 256 MB: not a report of ffit");
    ffit::throw_if_stop_requested();
  }
  return parse_fit(text, path);
}

FittedFeature parse_fit(const std::string& text, const std::string& path) {
  json r;
  try {
    r = json::parse(text);
  } catch (const json::exception&) {
    throw ffit::InvalidInput(path, "is not a JSON report of 'ffit fit', 'recognize' or 'extend'");
  }
  if (!r.is_object()) throw ffit::InvalidInput(path, "is not a JSON report of 'ffit fit', 'recognize' or 'extend'");
  FittedFeature::Source source;
  if (r.contains("input")) {
    const json& in = r["input"];
    if (!in.is_object() || !in.contains("fingerprint") || !in["fingerprint"].is_string() || !in.contains("points") ||
        !in["points"].is_number_unsigned())
      throw ffit::InvalidInput(path, "'input' does not say which scan the report was made from (file, points, fingerprint)");
    source.fingerprint = in["fingerprint"].get<std::string>();
    source.points = in["points"].get<std::size_t>();
    source.file = in.contains("file") && in["file"].is_string() ? in["file"].get<std::string>() : std::string("?");
  }
  if (r.contains("candidates") && r.contains("type") && r["type"].is_string()) { // recognize: the chosen candidate
    const std::string type = r["type"].get<std::string>();
    json chosen;
    if (!r["candidates"].is_array()) throw ffit::InvalidInput(path, "'candidates' is not a list");
    for (const json& c : r["candidates"])
      if (c.is_object() && c.contains("template") && c["template"].is_string() && c["template"].get<std::string>() == type) chosen = c;
    if (chosen.is_null()) throw ffit::InvalidInput(path, "recognized '" + type + "': no feature to deform");
    r = chosen;
  }
  if (!r.contains("template") || !r["template"].is_string()) throw ffit::InvalidInput(path, "has no 'template'");
  if (r.contains("found") && !r["found"].is_boolean()) throw ffit::InvalidInput(path, "'found' is not true or false");
  const bool found = r.value("found", true);
  const std::string type = r["template"].get<std::string>();
  ffit::TemplateType t;
  try {
    t = ffit::template_type_from_string(type);
  } catch (const ffit::InvalidArgument&) {
    throw ffit::InvalidInput(path, "names an unknown template '" + type + "'");
  }
  FittedFeature f;
  f.source = source;
  f.found = found;
  if (r.contains("steps")) {
    if (!r["steps"].is_array()) throw ffit::InvalidInput(path, "'steps' is not a list");
    if (r.contains("closed") && !r["closed"].is_boolean()) throw ffit::InvalidInput(path, "'closed' is not true or false");
    f.is_track = true;
    f.track.type = t;
    f.track.closed = r.value("closed", false);
    // each step's instance: its pose (a normal where its type has a base, a ridge's), its
    // intrinsics by name, each checked against its role
    const ffit::TemplateKind& kind = ffit::template_kind(t);
    const std::vector<ffit::ParameterSpec>& specs = kind.intrinsics();
    const double step_length = r.contains("step") && r["step"].is_number() && r["step"].get<double>() > 0 ? r["step"].get<double>() : 1.0;
    for (const json& s : r["steps"]) {
      ffit::TrackStep step;
      step.center = json_vec3(s, "center", path);
      step.axis = json_vec3(s, "axis", path);
      if (!(step.axis.norm() > 0)) throw ffit::InvalidInput(path, "a step's 'axis' is zero");
      step.axis.normalize();
      // a ridge's normal, a tube's section axis (a report of a round tube before issue 16 has none)
      const bool with_normal = kind.fitted_in_region();
      const ffit::Vec3 normal = with_normal                   ? json_vec3(s, "normal", path)
                                : s.contains("section_axis") ? json_vec3(s, "section_axis", path)
                                                             : ffit::any_perpendicular(step.axis);
      if (!(normal.cross(step.axis).norm() > 1e-9 * normal.norm()))
        throw ffit::InvalidInput(path, std::string("a step's '") + (with_normal ? "normal" : "section_axis") + "' and 'axis' do not make a frame");
      Eigen::VectorXd q(static_cast<Eigen::Index>(specs.size()));
      for (std::size_t i = 0; i < specs.size(); ++i) {
        // a parameter a report written before it lacks, where the report holds the alias that
        // scales it (a tube's semi-axes: its "radius"): the alias's value
        std::string key = specs[i].name;
        if (!s.contains(key))
          for (const auto& [alias, members] : kind.scale_aliases())
            if (s.contains(alias) && std::find(members.begin(), members.end(), key) != members.end()) key = alias;
        q[static_cast<Eigen::Index>(i)] = json_number(s, key, path);
        if (specs[i].role == ffit::ParameterRole::extent && !(q[static_cast<Eigen::Index>(i)] > 0))
          throw ffit::InvalidInput(path, "a step's " + specs[i].name + " is not positive");
      }
      const ffit::Vec3 n = (normal - normal.dot(step.axis) * step.axis).normalized();
      ffit::Patch strip;
      strip.center = step.center, strip.reference = step.axis, strip.length_x = step_length;
      strip.length_y = 4 * (specs.empty() ? 1.0 : q.cwiseAbs().maxCoeff());
      step.instance = kind.make(ffit::Pose::from_axes(step.center, n, step.axis), q, strip);
      f.track.steps.push_back(step);
    }
    const std::vector<ffit::TrackStep>& st = f.track.steps;
    const std::size_t n = st.size();
    if (n < (f.track.closed ? 3u : 2u)) throw ffit::InvalidInput(path, "holds too few steps to deform along");
    // a path through the centers needs consecutive centers apart, and no step straight back
    for (std::size_t i = 0; i < n; ++i) {
      if (!f.track.closed && i + 1 >= n) break;
      if (!((st[(i + 1) % n].center - st[i].center).norm() > 0)) throw ffit::InvalidInput(path, "holds two consecutive steps at the same center");
      if ((f.track.closed || (i >= 1 && i + 1 < n)) && !((st[(i + 1) % n].center - st[(i + n - 1) % n].center).norm() > 0))
        throw ffit::InvalidInput(path, "holds a step that goes straight back to the one before");
    }
    return f;
  }
  if (!r.contains("params") || !r["params"].is_object()) throw ffit::InvalidInput(path, "has no 'params'");
  if (!r.contains("patch") || !r["patch"].is_object()) throw ffit::InvalidInput(path, "has no 'patch'");
  const json& p = r["params"];
  const json& q = r["patch"];
  const ffit::Vec3 normal = json_vec3(p, "normal", path), axis = json_vec3(p, "axis", path);
  if (!(normal.norm() > 0) || !(normal.normalized().cross(axis).norm() > 1e-9)) throw ffit::InvalidInput(path, "'normal' and 'axis' do not make a frame");
  const ffit::Pose pose = ffit::Pose::from_axes(json_vec3(p, "center", path), normal.normalized(), axis);
  ffit::Patch patch;
  patch.center = json_vec3(q, "center", path);
  patch.reference = json_vec3(q, "reference", path);
  patch.length_x = json_number(q, "length_x", path);
  patch.length_y = json_number(q, "length_y", path);
  if (!(patch.length_x > 0) || !(patch.length_y > 0)) throw ffit::InvalidInput(path, "the patch's sides are not positive");
  // the intrinsics by name, each checked against its role
  const ffit::TemplateKind& kind = ffit::template_kind(t);
  if (!kind.fitted_in_region())
    throw ffit::InvalidInput(path, "template '" + type + "' without steps: a " + type + " is deformed from its 'extend' report");
  const std::vector<ffit::ParameterSpec>& specs = kind.intrinsics();
  Eigen::VectorXd intrinsic(static_cast<Eigen::Index>(specs.size()));
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const double x = specs[i].if_absent && !p.contains(specs[i].name) ? *specs[i].if_absent : json_number(p, specs[i].name, path);
    if (specs[i].role == ffit::ParameterRole::extent && !(x > 0)) throw ffit::InvalidInput(path, "'" + specs[i].name + "' is not positive");
    if (specs[i].role == ffit::ParameterRole::depth && !(x >= 0)) throw ffit::InvalidInput(path, "'" + specs[i].name + "' is negative");
    intrinsic[static_cast<Eigen::Index>(i)] = x;
  }
  f.single = kind.make(pose, intrinsic, patch);
  // its base (a report without one, or with a plane: the paper's plane)
  if (r.contains("base") && r["base"].is_object() && r["base"].contains("type")) {
    const json& b = r["base"];
    if (!b["type"].is_string()) throw ffit::InvalidInput(path, "the base's 'type' is not a name");
    ffit::Base base;
    try {
      base.type = ffit::base_type_from_string(b["type"].get<std::string>());
    } catch (const ffit::InvalidArgument& e) {
      throw ffit::InvalidInput(path, e.what());
    }
    if (base.type != ffit::BaseType::plane) {
      base.k1 = json_number(b, "k1", path), base.k2 = json_number(b, "k2", path);
      base.angle = json_number(b, "angle", path) * M_PI / 180;
      const double most = 1 / std::min(patch.length_x, patch.length_y);
      if (!(std::abs(base.k1) <= most && std::abs(base.k2) <= most))
        throw ffit::InvalidInput(path, "the base bends more than its patch allows (a radius of curvature below the patch's side)");
      Eigen::VectorXd q = f.single->parameters();
      f.single->base = base;
      Eigen::VectorXd with_base(q.size() + 3);
      with_base << q, base.k1, base.k2, base.angle;
      f.single->set_parameters(with_base);
    }
  }
  return f;
}

} // namespace ffit::cli
