// The registry of template types, and what the kinds share by default. A new type: its line below
// (docs/architecture.md).
#include "ffit/templates/kind.h"
#include "ffit/templates/parameters.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/stop.h"

namespace ffit {

// each type's file defines its kind
const TemplateKind& bump_kind();
const TemplateKind& ridge_kind();
const TemplateKind& hole_kind();
const TemplateKind& tube_kind();
const TemplateKind& step_kind();

const std::vector<const TemplateKind*>& template_kinds() {
  static const std::vector<const TemplateKind*> kinds = [] {
    std::vector<const TemplateKind*> k{&bump_kind(), &ridge_kind(), &hole_kind(), &tube_kind(), &step_kind()};
    for (std::size_t i = 0; i < k.size(); ++i)
      if (static_cast<std::size_t>(k[i]->type()) != i)
        throw std::logic_error("the registry of template types is out of order");
    return k;
  }();
  return kinds;
}

const TemplateKind& template_kind(TemplateType type) {
  const auto& kinds = template_kinds();
  const auto i = static_cast<std::size_t>(type);
  if (i >= kinds.size()) throw InvalidArgument("unknown template type " + std::to_string(i));
  return *kinds[i];
}

const TemplateKind& template_kind(const std::string& name) {
  std::string known;
  for (const TemplateKind* k : template_kinds()) {
    if (k->name() == name) return *k;
    known += (known.empty() ? "" : ", ") + k->name();
  }
  throw InvalidArgument("unknown template '" + name + "' (expected " + known + ")");
}

std::vector<TemplateType> region_types() {
  std::vector<TemplateType> types;
  for (const TemplateKind* k : template_kinds())
    if (k->fitted_in_region()) types.push_back(k->type());
  return types;
}

std::string to_string(TemplateType type) { return template_kind(type).name(); }
TemplateType template_type_from_string(const std::string& name) { return template_kind(name).type(); }
const TemplateKind& FeatureTemplate::kind() const { return template_kind(type()); }

std::string to_string(Direction d) { return d == Direction::reverse ? "reverse" : "forward"; }
Direction direction_from_string(const std::string& name) {
  if (name == "reverse") return Direction::reverse;
  if (name == "forward") return Direction::forward;
  throw InvalidArgument("unknown objective direction '" + name + "' (expected reverse or forward)");
}

// ---- the parameters' maps ------------------------------------------------------------------------

Eigen::VectorXd ParameterMap::to_q(const Eigen::VectorXd& x, Eigen::VectorXd* dq_dx) const {
  Eigen::VectorXd q = x;
  if (dq_dx) dq_dx->setOnes(x.size());
  for (const auto& [k, bound] : positive) {
    q[k] = bound / (1 + std::exp(-x[k]));
    if (dq_dx) (*dq_dx)[k] = q[k] * (1 - q[k] / bound);
  }
  for (const auto& [k, bound] : symmetric) {
    const double t = std::tanh(x[k] / bound);
    q[k] = bound * t;
    if (dq_dx) (*dq_dx)[k] = 1 - t * t;
  }
  for (const auto& [k, value] : frozen) {
    q[k] = value;
    if (dq_dx) (*dq_dx)[k] = 0;
  }
  return q;
}

Eigen::VectorXd ParameterMap::to_x(const Eigen::VectorXd& q) const {
  Eigen::VectorXd x = q;
  for (const auto& [k, bound] : positive) {
    const double f = std::clamp(q[k] / bound, 1e-9, 1 - 1e-9);
    x[k] = std::log(f / (1 - f));
  }
  for (const auto& [k, bound] : symmetric) x[k] = bound * std::atanh(std::clamp(q[k] / bound, -1 + 1e-12, 1 - 1e-12));
  return x;
}

// ---- what a kind does unless it says otherwise -----------------------------------------------------

std::unique_ptr<FeatureTemplate> TemplateKind::start(const Region&) const {
  throw InvalidArgument("a " + name() + " is not fitted in a region" +
                        (type() == TemplateType::tube ? ": tubes are fitted by extend" : ""));
}

void TemplateKind::canonicalize(FeatureTemplate&, bool) const {}
bool TemplateKind::turns_freely(const FeatureTemplate&) const { return turns_freely(); }

double TemplateKind::segment_length(const FeatureTemplate& t) const {
  const Patch* patch = t.base_patch();
  return patch ? patch->length_x : 0.0;
}
void TemplateKind::set_segment_length(FeatureTemplate& t, double length) const {
  if (Patch* patch = t.base_patch()) patch->length_x = length;
}
double TemplateKind::step_size(const FeatureTemplate& t) const {
  const std::vector<ParameterSpec>& specs = intrinsics();
  const Eigen::VectorXd q = t.parameters();
  for (std::size_t i = 0; i < specs.size(); ++i)
    if (specs[i].role == ParameterRole::extent) return q[6 + static_cast<Eigen::Index>(i)];
  return 0;
}

// Extents lie in (0, L/2) (docs/templates.md: the footprint lies inside the patch); a depth in
// (0, L), or stays 0 for a hole in a sheet; heights in (-2L, 2L).
ParameterMap TemplateKind::parameter_map(const FeatureTemplate& t, const Patch& patch) const {
  ParameterMap m;
  const double half = patch_size(patch) / 2;
  const Eigen::VectorXd q = t.parameters();
  const std::vector<ParameterSpec>& specs = intrinsics();
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const int k = 6 + static_cast<int>(i);
    switch (specs[i].role) {
      case ParameterRole::extent:
        m.positive.emplace_back(k, half);
        break;
      case ParameterRole::height:
        m.symmetric.emplace_back(k, 4 * half);
        break;
      case ParameterRole::depth:
        if (q[k] > 0)
          m.positive.emplace_back(k, 2 * half);
        else
          m.frozen.emplace_back(k, 0.0);
        break;
    }
  }
  // a curved base: curvatures within 1 / L (a radius of at least the patch, whose corners then
  // lie inside a cylinder's or sphere's side), the angle free; a sphere's k2 and angle, a
  // cylinder's k2, held
  if (t.base.type != BaseType::plane) {
    const int b = 6 + static_cast<int>(specs.size());
    m.symmetric.emplace_back(b, 1 / (2 * half));
    if (t.base.type == BaseType::quadric)
      m.symmetric.emplace_back(b + 1, 1 / (2 * half));
    else
      m.frozen.emplace_back(b + 1, t.base.type == BaseType::sphere ? q[b] : 0.0);
    if (t.base.type == BaseType::sphere) m.frozen.emplace_back(b + 2, 0.0);
  }
  return m;
}

bool base_keeps_slides(const FeatureTemplate& t) {
  return t.base.type == BaseType::plane ||
         (t.base.type == BaseType::cylinder && std::abs(std::cos(t.base.angle)) < 1e-3);
}

void carry_base(FeatureTemplate& t, const Pose& before) {
  Base& b = t.base;
  if (b.type == BaseType::plane) return;
  const Pose after = t.pose();
  const Vec3 d = std::cos(b.angle) * before.axis() + std::sin(b.angle) * before.v();
  if (after.normal().dot(before.normal()) < 0) b.k1 = -b.k1, b.k2 = -b.k2;
  double a = std::atan2(d.dot(after.v()), d.dot(after.axis()));
  if (a > M_PI / 2) a -= M_PI;
  if (a <= -M_PI / 2) a += M_PI;
  b.angle = b.type == BaseType::sphere ? 0.0 : a;
}

std::unique_ptr<ObjectiveTerm> TemplateKind::objective_term(const StageContext&, const FeatureTemplate&) const {
  return nullptr;
}

std::optional<Refinement> TemplateKind::refine(const Region&, FeatureTemplate&, Direction) const {
  return std::nullopt;
}

Verdict TemplateKind::judge(const Region&, const FeatureTemplate&, const Evidence& e) const {
  Verdict v;
  v.found = e.bic < e.base_bic;
  if (!v.found) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "it explains the points no better than its flat base alone for its extra parameters (BIC %.4g "
                  "against %.4g; sigma %.4g "
                  "against %.4g)",
                  e.bic, e.base_bic, e.sigma, e.plane_sigma);
    v.failure = text;
  }
  return v;
}

void TemplateKind::boundary_variances(const Region&, const FeatureTemplate&, const VoidEvidence*,
                                      Eigen::VectorXd&) const {}

std::optional<VoidEvidence> TemplateKind::void_evidence(const Region&, const FeatureTemplate&) const {
  return std::nullopt;
}

std::vector<Vec3> TemplateKind::footprint_border(const FeatureTemplate&, int) const { return {}; }

bool TemplateKind::supports(const FeatureTemplate&, const Vec3&) const { return false; }
Vec3 TemplateKind::onto_base(const FeatureTemplate&, const Vec3& p) const { return p; }

double TemplateKind::curvature_radius(const FeatureTemplate&) const { return std::numeric_limits<double>::infinity(); }
double TemplateKind::bend_width(const FeatureTemplate&) const { return std::numeric_limits<double>::infinity(); }

std::vector<Vec3> TemplateKind::deform(const std::vector<Vec3>&, const FeatureTemplate&,
                                       const std::map<std::string, double>&, double) const {
  throw InvalidArgument("deform: a " + name() + " instance has no patch to edit in" +
                        (type() == TemplateType::tube ? "; deform its track" : ""));
}

Section TemplateKind::section(const FeatureTemplate&, int, double) const {
  throw InvalidArgument("a " + name() + " has no cross-section to sweep along a path");
}

// ---- edits ----------------------------------------------------------------------------------------

std::unique_ptr<FeatureTemplate> scaled(const FeatureTemplate& fitted, const std::map<std::string, double>& factors) {
  auto out = fitted.clone();
  Eigen::VectorXd q = fitted.parameters();
  const std::vector<std::string> names = fitted.parameter_names();
  for (std::size_t i = 6; i < names.size(); ++i) {
    const auto f = factors.find(names[i]);
    if (f != factors.end()) q[static_cast<Eigen::Index>(i)] *= f->second;
  }
  out->set_parameters(q);
  return out;
}

double patch_weight(const PatchFrame& frame, const Patch& patch, const Vec3& p, double offset, double falloff) {
  const Vec3 d = p - frame.c;
  const double s = d.dot(frame.e1), t = d.dot(frame.e2);
  const double side = std::min(patch.length_x, patch.length_y);
  return smoothstep((patch.length_x / 2 - std::abs(s)) / (falloff * patch.length_x)) *
         smoothstep((patch.length_y / 2 - std::abs(t)) / (falloff * patch.length_y)) *
         smoothstep((side / 2 - std::abs(offset)) / (falloff * side));
}

std::vector<Vec3> deform_height_field(const std::vector<Vec3>& points, const FeatureTemplate& before, double falloff,
                                      const std::function<double(double, double)>& z_before,
                                      const std::function<double(double, double)>& z_after) {
  const Patch* patch = before.base_patch();
  if (!patch) throw InvalidArgument("deform: a " + before.name() + " has no patch");
  const Pose pose = before.pose();
  const PatchFrame frame = patch_frame(*patch, pose);
  const Vec3 n = pose.normal();
  std::vector<Vec3> out(points);
  for (std::size_t k = 0; k < out.size(); ++k) {
    if ((k & 4095) == 0) throw_if_stop_requested();
    Vec3& p = out[k];
    const Vec3 l = pose.to_local(p);
    // (how far off the template's surface: a far level of a step, a bump's apex, are on it)
    const double w = patch_weight(frame, *patch, p, above_base(before.base, l) - z_before(l.x(), l.y()), falloff);
    if (w == 0) continue;
    p += w * (z_after(l.x(), l.y()) - z_before(l.x(), l.y())) * n;
  }
  return out;
}

FeatureParameters typed_parameters(const FeatureTemplate& t) {
  std::any params = t.typed_parameters();
  if (!params.has_value()) throw InvalidArgument("a " + t.name() + "'s class hands out no parameter struct");
  return FeatureParameters(std::move(params), t.name());
}

} // namespace ffit
