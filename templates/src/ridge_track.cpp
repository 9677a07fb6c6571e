// The ridge's tracking (its extendable kind, extendable.h): the first instance by Algorithm 1's
// ridge-versus-plane test about the start, the strip about each instance's crest, the foot that
// must stay covered ahead, and the crest and height its data must support. Built into the extend
// library, whose driver (extend/src/track.cpp) it plugs into.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "ffit/extend/edits.h"
#include "ffit/extend/extendable.h"
#include "ffit/extend/path.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/numeric.h"
#include "ffit/templates/ridge.h"

namespace ffit {

const TemplateKind& ridge_kind();

namespace {

using edits::check_wave;
using edits::Polyline;
using edits::samples_of;
using edits::scale_factors;

// Points near a ridge instance: within `half_length` of its center along its axis, `reach` across
// it, and a band about the ridge's height along its normal.
std::vector<Vec3> ridge_region(const PointSetDistance& data, const TrackStep& s, double half_length) {
  const Pose pose = Pose::from_axes(s.center, s.normal(), s.axis);
  const double w = s.width(), h = s.value("height");
  const double reach = 2.0 * w;
  const double lo = std::min(0.0, h) - 0.75 * w, hi = std::max(0.0, h) + 0.75 * w;
  std::vector<Vec3> out;
  for (std::size_t i :
       data.within(s.center, std::sqrt(half_length * half_length + reach * reach + std::max(lo * lo, hi * hi)))) {
    const Vec3 l = pose.to_local(data.point(i));
    if (std::abs(l.x()) <= half_length && std::abs(l.y()) <= reach && l.z() >= lo && l.z() <= hi)
      out.push_back(data.point(i));
  }
  return out;
}

// Why the data does not support a ridge instance (empty where it does): its crest lies off the
// data (no point within three noise levels, five spacings and a tenth of its height of it: a
// random spot of a sampled surface has none within five spacings in 3e-8 of the draws, within
// 2.5 in 1.3%, which stopped an edited ridge's track), or its height is beyond the
// spread of its points along its normal (half again their 2% to 98% range and three noise
// levels): a template flown off its data, a "ridge" fitted across a cylinder. `pts`: the
// instance's region.
std::string ridge_unsupported(const PointSetDistance& data, const std::vector<Vec3>& pts, const TrackStep& s,
                              double noise, double spacing) {
  const double h = s.value("height");
  const Vec3 crest = s.center + h * s.normal();
  const double reach = 3 * noise + 5 * spacing + 0.1 * std::abs(h), off = data.closest(crest).distance;
  char text[240];
  if (!(off <= reach)) {
    std::snprintf(text, sizeof text,
                  "the ridge's crest at (%.4g, %.4g, %.4g) lies %.4g from the data (more than %.4g: three noise "
                  "levels, five spacings and a tenth of its height)",
                  crest.x(), crest.y(), crest.z(), off, reach);
    return text;
  }
  std::vector<double> along;
  for (const Vec3& p : pts) along.push_back((p - s.center).dot(s.normal()));
  const double spread = along.size() >= 10 ? quantile(along, 0.98) - quantile(along, 0.02) : 0.0;
  if (!(std::abs(h) <= 1.5 * spread + 3 * noise)) {
    std::snprintf(text, sizeof text, "the ridge's height %.4g is beyond its points' spread along its normal (%.4g)", h,
                  spread);
    return text;
  }
  return "";
}

// The first ridge instance: Algorithm 1's ridge-versus-plane test on balls of growing size
// around the start, until the ball holds the ridge's whole foot with flat ground either side
// (radius at least 2.5 half-widths beyond the crest, measured from the start: an off-crest start's
// ball must reach past the far foot). A ridge no ball that large confirmed is tried once more on
// the points about its own crest across the start, 2.5 half-widths either side: the same ridge there (height
// and half-width within a quarter, axis within 20 degrees, crest within a quarter half-width) or
// none (a small ball over a ridge's foot takes the foot's bend for a ridge of its own); on a strip
// of it 3 half-widths long, where a curved ridge is straight.
TrackStep fit_ridge_start(const PointSetDistance& data, const Vec3& start, double spacing, double length, Engine engine,
                          const std::string& source) {
  // the ridge a ball about `at` of radius R holds, across `at`, and the ball's noise (none where the
  // ball holds no ridge of the surface with `at` over its foot and near its surface)
  // (`strip`: only the ball's points within `strip` of `at` along that ridge's axis and 2.5 of its
  // half-widths across it: a short piece of a curved ridge is straight)
  const auto ridge_in = [&](const Vec3& at, double R, double* noise,
                            const TrackStep* strip = nullptr) -> std::optional<TrackStep> {
    std::vector<std::size_t> idx = data.within(at, R);
    if (strip) {
      const Pose frame = Pose::from_axes(at, strip->normal(), strip->axis);
      std::vector<std::size_t> kept;
      for (std::size_t i : idx) {
        const Vec3 l = frame.to_local(data.point(i));
        if (std::abs(l.x()) <= 1.5 * strip->width() && std::abs(l.y()) <= 2.5 * strip->width()) kept.push_back(i);
      }
      idx = std::move(kept);
    }
    if (idx.size() < 60 || idx.size() > 40000) return std::nullopt;
    Geometry g;
    g.points.reserve(idx.size());
    for (std::size_t i : idx) g.points.push_back(to_point(data.point(i)));
    Region region;
    try {
      region = prepare_region(g, source, engine);
    } catch (const InvalidInput&) { // a small ball of collinear or identical points: grow it
      return std::nullopt;
    }
    // a ridge only where it explains the ball clearly better than a plane (Algorithm 1's test)
    RecognizeOptions ro;
    ro.types = {TemplateType::ridge};
    ro.fit.engine = engine;
    const Recognition rec = recognize(region, ro);
    // (on the strip the ridge fitted there, found or not, where it halves the base plane's
    // sigma: on an exact mesh of a curved ridge the straight ridge misses by more than the
    // mesh's noise, and the base alone wins by BIC, taking the crest for strays)
    const FitResult& fitted = rec.candidates.front();
    if (strip ? !(fitted.sigma < 0.5 * fitted.plane_sigma) : rec.type != TemplateType::ridge) return std::nullopt;
    const auto* ridge = dynamic_cast<const RidgeTemplate*>(fitted.fitted.get());
    if (ridge == nullptr) return std::nullopt;
    const RidgeParams& p = ridge->params;
    TrackStep s;
    s.axis = p.pose.axis();
    s.center = p.pose.center + (at - p.pose.center).dot(s.axis) * s.axis; // across the start
    // the instance on the strip of its region: a step long, two half-widths either side
    auto instance = std::make_shared<RidgeTemplate>(*ridge);
    instance->patch.length_x = length, instance->patch.length_y = 4 * p.half_width;
    s.instance = instances::moved(*instance, Pose{s.center, p.pose.rotation});
    *noise = region.noise * region.scale;
    const Vec3 l = p.pose.to_local(at);
    Eigen::VectorXd d;
    s.instance->surface_distances({at}, d);
    if (!(p.half_width > 2 * spacing) || !(std::abs(p.height) > 4 * *noise) || !(p.half_width < R) ||
        !(std::abs(p.height) < R) || !(std::abs(l.y()) < p.half_width) || !(std::abs(d[0]) < 0.25 * p.half_width))
      return std::nullopt;
    return s;
  };
  std::optional<TrackStep> found, candidate;
  double noise = 0;
  for (double R = 8 * spacing; R < 300 * spacing; R *= 1.5) {
    if (data.within(start, R).size() > 40000) break;
    double n = 0;
    const std::optional<TrackStep> s = ridge_in(start, R, &n);
    if (!s) continue;
    candidate = s, noise = n;
    const double off = std::abs(Pose::from_axes(s->center, s->normal(), s->axis).to_local(start).y());
    if (R >= 2.5 * s->width() + off) {
      found = s;
      break;
    }
  }
  if (!found && candidate) {
    // (its own crest's ball: the same ridge there, or none)
    const double w = candidate->width(), h = candidate->value("height");
    double n = 0;
    const std::optional<TrackStep> again =
        ridge_in(candidate->center + h * candidate->normal(), 3 * w, &n, &*candidate);
    if (again && std::abs(again->width() / w - 1) < 0.25 && std::abs(std::abs(again->value("height") / h) - 1) < 0.25 &&
        std::abs(again->axis.dot(candidate->axis)) > std::cos(20 * M_PI / 180) &&
        (again->center - candidate->center).norm() < 0.25 * w)
      found = candidate;
  }
  if (!found) throw InvalidInput(source, "no ridge fits the data near the start point");
  const std::string why = ridge_unsupported(data, ridge_region(data, *found, found->width()), *found, noise, spacing);
  if (!why.empty()) throw InvalidInput(source, "no ridge fits the data near the start point: " + why);
  return *found;
}

// ---- edits ---------------------------------------------------------------------------------------

// A tracked ridge edited along its path. Its path's samples carry the
// instances' centers (the crest's foot on the base), normals and intrinsics (height h, half-width
// w). A ridge is a relief on a surface, so its edits, as a fitted ridge's, move the points along
// the normal only: each point loses the old ridge's height above it, `h phi(y / w)` with y its
// offset across the old path (in the base, along normal x tangent), and gains the new ridge's,
// with y across the new path. The edits change h and w, wave the path sideways in its base (along
// the across direction) or unroll it along its first tangent (the normal carried unturned): the
// crest is lowered where it was and raised where it goes, and the surface keeps its points' places
// in the base (nothing folds over the unmoved surface around it). A scale and a wave fade in over
// `end_band` half-widths from the path's ends, as a tube's do; beyond a half-width of both paths
// nothing moves.
struct RidgePath : Polyline {
  std::vector<Vec3> n; // unit normals (square to the path)
  std::vector<double> h, w;

  // the tangent at sample i (central difference)
  Vec3 tangent(std::size_t i) const { return (c[std::min(i + 1, c.size() - 1)] - c[i == 0 ? 0 : i - 1]).normalized(); }
  // the normals squared to the tangents again, after the centers moved
  void square_normals() {
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Vec3 t = tangent(i);
      n[i] = (n[i] - n[i].dot(t) * t).normalized();
    }
  }
  // Where p lies by the path: the nearest segment's foot (`samples`: a search structure of c),
  // its fraction, the normal there and the offset y across; false far from the path.
  struct Foot {
    std::size_t seg = 0;
    double f = 0, y = 0;
    Vec3 normal = Vec3::Zero();
  };
  bool foot_of(const Vec3& p, const PointSetDistance& samples, double reach, Foot& out) const {
    bool found = false;
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j : samples.within(p, reach))
      for (std::size_t i : {j == 0 ? std::size_t(0) : j - 1, j}) {
        if (i >= segments()) continue;
        const Vec3 a = c[i], d = c[i + 1] - a;
        const double fi = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
        const double dist = (a + fi * d - p).norm();
        if (dist < best) best = dist, out.seg = i, out.f = fi, found = true;
      }
    if (!found) return false;
    const Vec3 t = (c[out.seg + 1] - c[out.seg]).normalized(), m = (1 - out.f) * n[out.seg] + out.f * n[out.seg + 1];
    out.normal = (m - m.dot(t) * t).normalized();
    out.y = (p - ((1 - out.f) * c[out.seg] + out.f * c[out.seg + 1])).dot(out.normal.cross(t));
    return true;
  }
  // The ridge's height `h phi(y / w)` at a foot (phi of docs/templates.md; zero beyond a half-width).
  double height_at(const Foot& ft) const {
    const double v = ft.y / at(w, ft.seg, ft.f);
    return std::abs(v) < 1 ? at(h, ft.seg, ft.f) * std::pow(1 - v * v, 3) : 0.0;
  }
};

std::vector<Vec3> deform_ridge(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                               const DeformOptions& o) {
  if (track.closed) throw InvalidEdit("a closed ridge track cannot be edited (its crest closes on itself)");
  const TrackPath tp = track_path(track, 16);
  RidgePath old;
  old.c = tp.centers, old.n = tp.normals;
  for (const Eigen::VectorXd& q : tp.intrinsics) old.h.push_back(q[0]), old.w.push_back(std::max(q[1], 1e-12));
  old.update_arc();
  const std::vector<double> end_weight = old.end_weights(old.w, o.end_band);
  RidgePath now = old;
  for (const Edit& e : edits) {
    if (e.kind == Edit::Kind::scale) {
      const std::map<std::string, double> f = scale_factors({e}, ridge_kind());
      for (std::size_t i = 0; i < now.c.size(); ++i) {
        now.h[i] *= 1 + (f.at("height") - 1) * end_weight[i];
        now.w[i] *= 1 + (f.at("half_width") - 1) * end_weight[i];
      }
    } else if (e.kind == Edit::Kind::wave) {
      check_wave(e);
      std::vector<Vec3> across(now.c.size());
      for (std::size_t i = 0; i < now.c.size(); ++i) across[i] = now.n[i].cross(now.tangent(i)).normalized();
      for (std::size_t i = 0; i < now.c.size(); ++i)
        now.c[i] += end_weight[i] * e.amplitude * std::sin(2 * M_PI * now.arc[i] / e.wavelength) * across[i];
      now.square_normals();
      now.update_arc();
    } else {
      const Vec3 t0 = now.tangent(0), n0 = now.n[0];
      for (std::size_t i = 1; i < now.c.size(); ++i) now.c[i] = now.c[0] + now.arc[i] * t0;
      for (Vec3& n : now.n) n = n0;
      now.update_arc();
    }
  }
  // (a point within a half-width of the path, at most |h| off its base, lies this near a sample)
  const auto reach_of = [](const RidgePath& p) {
    double w_max = 0, h_max = 0, segment_max = 0;
    for (std::size_t i = 0; i < p.segments(); ++i)
      w_max = std::max(w_max, p.w[i]), h_max = std::max(h_max, std::abs(p.h[i])),
      segment_max = std::max(segment_max, (p.c[i + 1] - p.c[i]).norm());
    return 1.1 * std::hypot(w_max, h_max) + segment_max;
  };
  const PointSetDistance old_samples = samples_of(old.c), new_samples = samples_of(now.c);
  const double old_reach = reach_of(old), new_reach = reach_of(now);
  // (where only the sections changed, a point keeps its foot: no edit moves nothing)
  bool path_moved = false;
  for (const Edit& e : edits) path_moved = path_moved || e.kind != Edit::Kind::scale;
  std::vector<Vec3> out(points);
  for (std::size_t k = 0; k < out.size(); ++k) {
    if ((k & 4095) == 0) throw_if_stop_requested();
    Vec3& p = out[k];
    RidgePath::Foot was, is;
    const bool by_old = old.foot_of(p, old_samples, old_reach, was);
    const Vec3 base = by_old ? Vec3(p - old.height_at(was) * was.normal) : p;
    if (!path_moved) is = was;
    const bool by_new = path_moved ? now.foot_of(base, new_samples, new_reach, is) : by_old;
    p = by_new ? Vec3(base + now.height_at(is) * is.normal) : base;
  }
  return out;
}

class RidgeTracking final : public ExtendableKind {
 public:
  TemplateType type() const override { return TemplateType::ridge; }
  std::size_t least_points() const override { return 60; }
  std::string start_lies() const override { return "on or near a ridge"; }
  double half_length_per_step() const override { return 1.0; }

  TrackStep first_instance(const PointSetDistance& data, const Vec3& start, double spacing, const TrackOptions& o,
                           const std::string& source) const override {
    require_engine(o.engine);
    return fit_ridge_start(data, start, spacing, 1.0, o.engine, source);
  }

  std::vector<Vec3> region(const PointSetDistance& data, const TrackStep& s, double half_length,
                           double) const override {
    return ridge_region(data, s, half_length);
  }

  // The points over its foot (|y| < w) must stay covered as the ridge leaves the data across a
  // border at a slant: its region keeps most of its points while half its foot is gone.
  bool keeps_core() const override { return true; }
  std::function<bool(const Vec3&)> in_core(const TrackStep& s) const override {
    return [center = s.center, across = Vec3(s.normal().cross(s.axis)), w = s.width()](const Vec3& p) {
      return std::abs((p - center).dot(across)) < w;
    };
  }

  std::string unsupported(const PointSetDistance& data, const std::vector<Vec3>& pts, const TrackStep& s, double noise,
                          double spacing) const override {
    return ridge_unsupported(data, pts, s, noise, spacing);
  }

  std::vector<Vec3> deform(const std::vector<Vec3>& points, const Track& track, const std::vector<Edit>& edits,
                           const DeformOptions& o, const std::vector<Vec3>&) const override {
    return deform_ridge(points, track, edits, o);
  }
};

} // namespace

const ExtendableKind& ridge_tracking() {
  static const RidgeTracking kind;
  return kind;
}

Track track_ridge(const PointSetDistance& data, const Vec3& start, const TrackOptions& o, const std::string& source) {
  return extend(TemplateType::ridge, data, start, o, source);
}

Track track_ridge(const std::vector<Point>& points, const Vec3& start, const TrackOptions& o,
                  const std::string& source) {
  return extend(TemplateType::ridge, points, start, o, source);
}

} // namespace ffit
