// Shape control: template coordinates of a scan's points, changed parameters, points back. A
// fitted template's edit is its kind's (kind.h), a track's its extendable kind's (extendable.h).
#include "ffit/extend/deform.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "ffit/distance/distance.h"
#include "ffit/extend/edits.h"
#include "ffit/extend/extendable.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace edits {

std::map<std::string, double> scale_factors(const std::vector<Edit>& edits, const TemplateKind& kind) {
  std::map<std::string, double> f;
  std::map<std::string, std::vector<std::string>> names;
  std::string list;
  for (const ParameterSpec& p : kind.intrinsics()) {
    f[p.name] = 1, names[p.name] = {p.name};
    list += (list.empty() ? "" : ", ") + p.name;
  }
  for (const auto& [alias, scaled] : kind.scale_aliases()) {
    names[alias] = scaled;
    list += ", " + alias;
  }
  const std::string what = "a " + kind.name();
  for (const Edit& e : edits) {
    if (e.kind != Edit::Kind::scale)
      throw InvalidEdit(std::string(e.kind == Edit::Kind::wave ? "a wave" : "straightening") + ": " + what +
                        " has no path to bend; waves and straightening apply to an extended tube or ridge");
    if (!(e.factor > 0) || !std::isfinite(e.factor))
      throw InvalidEdit("the scale of " + e.parameter + " by " + message_number(e.factor) +
                        ": the factor must be a positive number");
    const auto n = names.find(e.parameter);
    if (n == names.end()) throw InvalidEdit(what + " has no parameter '" + e.parameter + "' (" + list + ")");
    for (const std::string& name : n->second) f[name] *= e.factor;
  }
  return f;
}

void check_wave(const Edit& e) {
  if (!(e.wavelength > 0) || !std::isfinite(e.wavelength) || !std::isfinite(e.amplitude))
    throw InvalidEdit("a wave: its wavelength must be positive and its amplitude finite");
}

std::vector<double> Polyline::end_weights(const std::vector<double>& w, double band) const {
  std::vector<double> out(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) out[i] = smoothstep(std::min(arc[i], length() - arc[i]) / (band * w[i]));
  return out;
}

PointSetDistance samples_of(const std::vector<Vec3>& c) {
  std::vector<Point> pts;
  for (const Vec3& v : c) pts.push_back(to_point(v));
  return PointSetDistance(pts);
}

} // namespace edits

namespace {

using edits::scale_factors;

std::vector<Vec3> deform_fitted(const std::vector<Vec3>& points, const FeatureTemplate& fitted,
                                const std::vector<Edit>& edits, const DeformOptions& o) {
  if (!(o.falloff > 0) || !(o.falloff < 0.5)) throw InvalidArgument("deform: the falloff must lie in (0, 0.5)");
  const TemplateKind& kind = fitted.kind();
  if (fitted.base_patch() == nullptr)
    throw InvalidArgument("deform: a " + kind.name() + " instance has no patch; deform its track");
  const std::map<std::string, double> factors = scale_factors(edits, kind);
  // an extent the data did not resolve has nothing to scale (a sharp step's half-width)
  const std::vector<std::string> names = fitted.parameter_names();
  const Eigen::VectorXd q = fitted.parameters();
  for (std::size_t i = 0; i < kind.intrinsics().size(); ++i) {
    const ParameterSpec& spec = kind.intrinsics()[i];
    const double value = q[6 + static_cast<Eigen::Index>(i)];
    if (spec.role == ParameterRole::extent && factors.at(spec.name) != 1 && std::abs(value) < o.resolution)
      throw InvalidEdit("the " + kind.name() + "'s " + spec.name + " " + message_number(value) +
                        " is below the scan's point spacing " + message_number(o.resolution) +
                        ": the data measured no " + spec.name + " to scale, so it cannot be scaled");
  }
  return kind.deform(points, fitted, factors, o.falloff);
}

std::vector<Vec3> deform_tracked(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                                 const DeformOptions& o, const std::vector<Vec3>& normals) {
  const bool with_normals = !normals.empty();
  if (with_normals && normals.size() != points.size()) throw InvalidArgument("deform: one normal per point, or none");
  if (!(o.end_band > 0)) throw InvalidArgument("deform: the end band must be positive");
  const ExtendableKind* kind = extendable_kind(track.type);
  if (!kind) throw InvalidArgument("deform: a " + to_string(track.type) + " is not extended along a track");
  return kind->deform(points, track, edits, o, normals);
}

// The points in their working frame (frame.h), the edits' lengths with them; identity frames
// (every scan of moderate magnitude) leave the numbers as they are.
struct Framed {
  Frame frame;
  std::vector<Vec3> points;
  std::vector<Edit> edits;
  DeformOptions options;
};

Framed framed(const std::vector<Vec3>& points, const std::vector<Edit>& edits, const DeformOptions& o) {
  Framed f{working_frame(points), points, edits, o};
  if (f.frame.identity()) return f;
  for (Vec3& p : f.points) p = f.frame.to_local(p);
  for (Edit& e : f.edits) e.amplitude /= f.frame.scale, e.wavelength /= f.frame.scale;
  f.options.resolution /= f.frame.scale;
  return f;
}

std::vector<Vec3> to_world(std::vector<Vec3> moved, const Frame& frame) {
  for (Vec3& p : moved) p = frame.to_world(p);
  return moved;
}

} // namespace

std::vector<Vec3> deform(const std::vector<Vec3>& points, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                         const DeformOptions& o) {
  const Framed f = framed(points, edits, o);
  if (f.frame.identity()) return deform_fitted(points, fitted, edits, o);
  return to_world(deform_fitted(f.points, *to_frame(fitted, f.frame.offset, f.frame.scale), f.edits, f.options),
                  f.frame);
}

std::vector<Vec3> deform(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                         const DeformOptions& o, const std::vector<Vec3>& normals) {
  const Framed f = framed(points, edits, o);
  if (f.frame.identity()) return deform_tracked(points, track, edits, o, normals);
  const Track local = to_frame(track, f.frame.offset, f.frame.scale);
  return to_world(deform_tracked(f.points, local, f.edits, f.options, normals), f.frame);
}

} // namespace ffit
