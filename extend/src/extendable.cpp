// What the driver and the extendable kinds share: instances moved, laid out a step long and
// refitted; the kinds' defaults; the registry of extendable types.
#include "ffit/extend/extendable.h"

#include <cmath>

#include "ffit/kernel/bfgs.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"

namespace ffit {

// each extendable type's file defines its kind (templates/src/TYPE_track.cpp)
const ExtendableKind& tube_tracking();
const ExtendableKind& ridge_tracking();

const ExtendableKind* extendable_kind(TemplateType type) {
  for (const ExtendableKind* k : {&tube_tracking(), &ridge_tracking()})
    if (k->type() == type) return k;
  return nullptr;
}

namespace instances {

// A pose with `axis` as its axis exactly and the normal nearest `normal_hint` square to it.
Pose pose_along(const Vec3& center, const Vec3& axis, const Vec3& normal_hint) {
  const Vec3 u = axis.normalized();
  Vec3 n = normal_hint - normal_hint.dot(u) * u;
  n = n.norm() > 1e-9 ? Vec3(n.normalized()) : any_perpendicular(u);
  return Pose::from_axes(center, n, u);
}

// An instance moved to a pose, its intrinsics kept; a patch (a ridge's strip) centred on it
// along its axis.
std::shared_ptr<FeatureTemplate> moved(const FeatureTemplate& t, const Pose& pose) {
  std::shared_ptr<FeatureTemplate> out = t.clone();
  Eigen::VectorXd q = t.parameters();
  q.head<3>() = pose.center, q.segment<3>(3) = pose.rotation;
  out->set_parameters(q);
  if (Patch* patch = out->base_patch()) patch->center = pose.center, patch->reference = pose.axis();
  return out;
}

std::shared_ptr<FeatureTemplate> with_length(const FeatureTemplate& t, double step) {
  std::shared_ptr<FeatureTemplate> out = t.clone();
  out->kind().set_segment_length(*out, step);
  return out;
}

double step_for(const TrackOptions& o, const TrackStep& s) { return o.step > 0 ? o.step : 0.8 * s.local_radius(); }

InstanceFit refit(const std::vector<Vec3>& world, const FeatureTemplate& start, double width, double c, WarmStart* warm,
                  Intrinsics mode) {
  const Pose frame = start.pose();
  std::vector<Vec3> pts;
  pts.reserve(world.size());
  for (const Vec3& p : world) pts.push_back(frame.to_local(p));
  const std::shared_ptr<FeatureTemplate> local = moved(start, Pose{});
  const std::vector<ParameterSpec>& specs = start.kind().intrinsics();
  const Eigen::VectorXd q0 = local->parameters();
  const auto K = static_cast<Eigen::Index>(specs.size());
  const Eigen::Index N = 5 + (mode == Intrinsics::free ? K : mode == Intrinsics::one_scale ? 1 : 0);
  const auto role = [&](Eigen::Index k) { return specs[static_cast<std::size_t>(k)].role; };
  // (the parameters past the intrinsics, a curved base's, are held at the start's: a ridge
  // whose start chose a cylinder or a sphere for its base keeps it along the track)
  const auto q_of = [&](const Eigen::VectorXd& x) {
    Eigen::VectorXd q = q0;
    q.head(6 + K) << 0, width * x[0], width * x[1], x[2], x[3], x[4], q0.segment(6, K);
    if (mode == Intrinsics::free)
      for (Eigen::Index k = 0; k < K; ++k)
        q[6 + k] = role(k) == ParameterRole::height ? q0[6 + k] + width * x[5 + k] : q0[6 + k] * std::exp(x[5 + k]);
    if (mode == Intrinsics::one_scale)
      for (Eigen::Index k = 0; k < K; ++k)
        if (role(k) == ParameterRole::extent) q[6 + k] = q0[6 + k] * std::exp(x[5]);
    return q;
  };
  const double n = static_cast<double>(std::max<std::size_t>(pts.size(), 1));
  const Objective f = [&](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    const Eigen::VectorXd q = q_of(x);
    local->set_parameters(q);
    Eigen::VectorXd d;
    Eigen::MatrixXd J;
    local->surface_distances(pts, d, &J);
    const Eigen::ArrayXd e = (-(d.array() / c).square()).exp();
    // d loss / d q for loss = 1 - exp(-d^2 / c^2)
    const Eigen::VectorXd gq = J.transpose() * (2 / (c * c) * d.array() * e).matrix();
    g.resize(N);
    g.head<5>() << width * gq[1], width * gq[2], gq[3], gq[4], gq[5];
    if (mode == Intrinsics::free)
      for (Eigen::Index k = 0; k < K; ++k) g[5 + k] = gq[6 + k] * (role(k) == ParameterRole::height ? width : q[6 + k]);
    if (mode == Intrinsics::one_scale) {
      g[5] = 0;
      for (Eigen::Index k = 0; k < K; ++k)
        if (role(k) == ParameterRole::extent) g[5] += gq[6 + k] * q[6 + k];
    }
    g /= n;
    return (1 - e).sum() / n;
  };
  BfgsOptions bo;
  bo.max_iterations = 100;
  bo.gradient_tolerance = 1e-9;
  bo.f_tolerance = 1e-12;
  if (warm && warm->inverse_hessian.rows() == N) bo.inverse_hessian = warm->inverse_hessian;
  BfgsResult r = bfgs_minimize(f, Eigen::VectorXd::Zero(N), bo);
  // a fit that ran off to no number (an extent over- or underflowing) is no fit: the start, at
  // no better than every point far
  if (!r.x.allFinite() || !q_of(r.x).allFinite() || !std::isfinite(r.f)) r.x.setZero(N), r.f = 1;
  if (warm) warm->inverse_hessian = r.inverse_hessian.allFinite() ? r.inverse_hessian : Eigen::MatrixXd();
  local->set_parameters(q_of(r.x));
  InstanceFit out;
  out.instance = std::shared_ptr<FeatureTemplate>(transformed(*local, frame.matrix(), frame.center, 1.0));
  if (Patch* patch = out.instance->base_patch()) *patch = *start.base_patch();
  out.loss = r.f;
  out.iterations = r.iterations;
  return out;
}

std::vector<Vec3> gather(const PointSetDistance& data, const std::vector<std::size_t>& indices) {
  std::vector<Vec3> pts;
  pts.reserve(indices.size());
  for (std::size_t i : indices) pts.push_back(data.point(i));
  return pts;
}

// The points near a tube instance: within `half_length` along the axis of `center` and within
// `reach` of the axis.
std::vector<Vec3> about_axis(const PointSetDistance& data, const Vec3& center, const Vec3& axis, double half_length,
                             double reach) {
  std::vector<Vec3> out;
  for (std::size_t i : data.within(center, std::hypot(half_length, reach))) {
    const Vec3 d = data.point(i) - center;
    const double along = d.dot(axis);
    if (std::abs(along) <= half_length && (d - along * axis).norm() <= reach) out.push_back(data.point(i));
  }
  return out;
}

} // namespace instances

// ---- what a kind does unless it says otherwise -----------------------------------------------------

InstanceFit ExtendableKind::refit(const std::vector<Vec3>& points, const TrackStep& start, double c, WarmStart* warm,
                                  Intrinsics mode) const {
  return instances::refit(points, *start.instance, start.width(), c, warm, mode);
}
std::function<bool(const Vec3&)> ExtendableKind::in_core(const TrackStep&) const {
  return [](const Vec3&) { return true; };
}
std::string ExtendableKind::unsupported(const PointSetDistance&, const std::vector<Vec3>&, const TrackStep&, double,
                                        double) const {
  return "";
}
std::string ExtendableKind::not_at_start(const PointSetDistance&, const TrackStep&, double) const { return ""; }
void ExtendableKind::carry_on(FeatureTemplate&, const std::vector<TrackStep>&) const {}
bool ExtendableKind::departs(const FeatureTemplate&, const FeatureTemplate&) const { return false; }
std::shared_ptr<FeatureTemplate> ExtendableKind::simpler(const FeatureTemplate&) const { return nullptr; }
std::vector<Vec3> ExtendableKind::deform(const std::vector<Vec3>&, const Track&, const std::vector<Edit>&,
                                         const DeformOptions&, const std::vector<Vec3>&) const {
  throw InvalidArgument("deform: a " + to_string(type()) + " track cannot be edited");
}

} // namespace ffit
