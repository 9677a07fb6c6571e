// Shape control: template coordinates of a scan's points, changed parameters, points back.
#include "ffit/extend/deform.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "ffit/distance/distance.h"
#include "ffit/extend/path.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"

namespace ffit {
namespace {

// The factor of every intrinsic parameter of a kind: the product of the edits' factors on it,
// by its own name or an alias of the kind (a bump's "radius" scales both radii); an edit of a
// name the kind does not have is refused, naming the ones it has.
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

// A sampled path: its samples and their arc length from the first; segment i joins samples i and
// i + 1. (The base of a tube's and a ridge's path below.)
struct Polyline {
  std::vector<Vec3> c;
  std::vector<double> arc;

  std::size_t segments() const { return c.size() - 1; }
  double length() const { return arc.back(); }
  void update_arc() {
    arc.assign(c.size(), 0.0);
    for (std::size_t i = 1; i < c.size(); ++i) arc[i] = arc[i - 1] + (c[i] - c[i - 1]).norm();
  }
  // a quantity of the samples at fraction f of segment i
  static double at(const std::vector<double>& v, std::size_t i, double f) { return (1 - f) * v[i] + f * v[i + 1]; }
  // The weight of an edit at each sample of an open path: rising from 0 at either end over
  // `band` of the local widths `w` (smoothstep), 1 beyond.
  std::vector<double> end_weights(const std::vector<double>& w, double band) const {
    std::vector<double> out(c.size());
    for (std::size_t i = 0; i < c.size(); ++i) out[i] = smoothstep(std::min(arc[i], length() - arc[i]) / (band * w[i]));
    return out;
  }
};

// A search structure of a path's samples, to find the segments near a point.
PointSetDistance samples_of(const std::vector<Vec3>& c) {
  std::vector<Point> pts;
  for (const Vec3& v : c) pts.push_back(to_point(v));
  return PointSetDistance(pts);
}

// A wave's amplitude and wavelength, checked.
void check_wave(const Edit& e) {
  if (!(e.wavelength > 0) || !std::isfinite(e.wavelength) || !std::isfinite(e.amplitude))
    throw InvalidEdit("a wave: its wavelength must be positive and its amplitude finite");
}

// ---- tubes ---------------------------------------------------------------------------------------

// A tube's path for mapping: samples 0..m (a closed path repeats its first sample at the end),
// each with its frame, its section's semi-axes (`ru` along the section's axis, `rv` square to it;
// `r` their mean) and the section axis's angle from the frame's normal towards its binormal
// (0 for a round tube, whose section turns with the frame); segment i joins samples i and i + 1.
struct Path : Polyline {
  std::vector<double> r, ru, rv, angle;
  std::vector<CurveFrame> frame;
  bool closed = false;

  // The section's frame at fraction f of segment i: the tangent along the segment, the normal
  // interpolated between the samples' and squared to it, turned by the section's angle there.
  void frame_at(std::size_t i, double f, Vec3& t, Vec3& n, Vec3& b) const {
    t = (c[i + 1] - c[i]).normalized();
    const Vec3 m = (1 - f) * frame[i].normal + f * frame[i + 1].normal;
    const Vec3 n0 = (m - m.dot(t) * t).normalized(), b0 = t.cross(n0);
    const double a = (1 - f) * angle[i] + f * angle[i + 1];
    n = std::cos(a) * n0 + std::sin(a) * b0;
    b = t.cross(n);
  }
};

Path path_of(const TrackPath& tp, bool round) {
  Path p;
  p.c = tp.centers, p.r = tp.radii, p.frame = tp.frames, p.closed = tp.closed;
  double last = 0;
  for (std::size_t i = 0; i < tp.size(); ++i) {
    const Eigen::VectorXd& q = tp.intrinsics[i];
    p.ru.push_back(round ? tp.radii[i] : std::max(q[0], 0.1 * tp.radii[i]));
    p.rv.push_back(round ? tp.radii[i] : std::max(q[1], 0.1 * tp.radii[i]));
    // the axis's angle, unwrapped by half turns (an ellipse turned by 180 degrees is itself)
    double a =
        round ? 0.0 : std::atan2(tp.normals[i].dot(tp.frames[i].binormal), tp.normals[i].dot(tp.frames[i].normal));
    if (i > 0) a = last + std::remainder(a - last, M_PI);
    p.angle.push_back(last = a);
  }
  if (tp.closed) {
    p.c.push_back(tp.centers.front()), p.r.push_back(tp.radii.front()), p.frame.push_back(tp.frames.front());
    p.ru.push_back(p.ru.front()), p.rv.push_back(p.rv.front());
    p.angle.push_back(last + std::remainder(p.angle.front() - last, M_PI));
  }
  p.update_arc();
  return p;
}

// Frames of changed centers: rotation-minimizing, the first normal kept.
void reframe(Path& p, bool closed) {
  TrackPath tp;
  tp.closed = closed;
  tp.centers.assign(p.c.begin(), p.c.end() - (closed ? 1 : 0));
  const Vec3 first = p.frame.front().normal;
  tp.update(&first);
  p.frame = tp.frames;
  if (closed) p.frame.push_back(tp.frames.front());
  p.update_arc();
}

// Where a point sits relative to the tube.
struct TubeCoordinates {
  bool inside = false;
  std::size_t segment = 0;
  double f = 0;        // fraction along the segment
  double along = 0;    // offset along the segment's tangent (beyond the path's ends)
  double x = 0, y = 0; // across, along the section's axis in its semi-axis ru and square to it in rv
};

// ---- ridges -------------------------------------------------------------------------------------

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
      const std::map<std::string, double> f = scale_factors({e}, template_kind(TemplateType::ridge));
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
  if (track.type == TemplateType::ridge) return deform_ridge(points, track, edits, o);
  if (track.type != TemplateType::tube)
    throw InvalidArgument("deform: a " + to_string(track.type) + " track cannot be edited; a tube's or a ridge's can");
  bool round = true;
  for (const TrackStep& s : track.steps) round = round && s.instance && s.instance->kind().turns_freely(*s.instance);
  const Path old = path_of(track_path(track, 16), round);
  // The edits, in order, on a copy of the path; the points are rebuilt around it, so their
  // cross-sections keep their shape (round, or the fitted ellipses, scaled by the edits). On an open path the radius
  // and the wave fade in over the first and last `end_band` radii, so that the tube's ends stay where they were (a tube
  // that runs on into data not tracked meets it without a step); straightening moves the whole tube.
  Path now = old;
  bool closed = old.closed;
  const std::vector<double> end_weight =
      old.closed ? std::vector<double>(old.c.size(), 1.0) : old.end_weights(old.r, o.end_band);
  for (const Edit& e : edits) {
    if (e.kind == Edit::Kind::scale) {
      // radius_u, radius_v, or radius (both)
      const std::map<std::string, double> f = scale_factors({e}, template_kind(TemplateType::tube));
      const double fu = f.at("radius_u"), fv = f.at("radius_v");
      for (std::size_t i = 0; i < now.r.size(); ++i) {
        now.ru[i] *= 1 + (fu - 1) * end_weight[i];
        now.rv[i] *= 1 + (fv - 1) * end_weight[i];
        now.r[i] = 0.5 * (now.ru[i] + now.rv[i]);
      }
    } else if (e.kind == Edit::Kind::wave) {
      check_wave(e);
      // a closed path takes a whole number of waves around, or it would not close
      double lambda = e.wavelength;
      if (closed) lambda = now.length() / std::max(1.0, std::round(now.length() / e.wavelength));
      for (std::size_t i = 0; i < now.c.size(); ++i)
        now.c[i] += end_weight[i] * e.amplitude * std::sin(2 * M_PI * now.arc[i] / lambda) * now.frame[i].normal;
      reframe(now, closed);
    } else {
      // unrolled along the first tangent, the frames carried along unturned; a closed path opens at its seam
      const CurveFrame f0 = now.frame.front();
      for (std::size_t i = 1; i < now.c.size(); ++i) now.c[i] = now.c[0] + now.arc[i] * f0.tangent;
      for (CurveFrame& f : now.frame) f = f0;
      closed = false;
      now.update_arc();
    }
  }

  // the old path's samples, to find the segments near a point
  const PointSetDistance samples = samples_of(old.c);
  double r_max = 0, segment_max = 0;
  for (std::size_t i = 0; i < old.segments(); ++i) {
    r_max = std::max(r_max, old.ru[i]);
    segment_max = std::max(segment_max, (old.c[i + 1] - old.c[i]).norm());
  }
  const double reach = 2.2 * r_max + segment_max;

  std::vector<Vec3> out(points);
  for (std::size_t k = 0; k < out.size(); ++k) {
    if ((k & 4095) == 0) throw_if_stop_requested();
    Vec3& p = out[k];
    // the segment whose wall the point fits best (where the path meets itself, the point's own
    // branch; with normals, also the one it faces away from)
    TubeCoordinates best;
    double best_score = std::numeric_limits<double>::infinity();
    for (std::size_t j : samples.within(p, reach)) {
      for (std::size_t i : {j == 0 ? std::size_t(0) : j - 1, j}) {
        if (i >= old.segments()) continue;
        const Vec3 a = old.c[i], d = old.c[i + 1] - a;
        const double f = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
        const Vec3 foot = a + f * d;
        const double r = old.at(old.r, i, f), ru = old.at(old.ru, i, f), rv = old.at(old.rv, i, f);
        Vec3 t, n, b;
        old.frame_at(i, f, t, n, b);
        const Vec3 q = p - foot;
        const double along = q.dot(t);
        const Vec3 across = q - along * t;
        const double x = q.dot(n) / ru, y = q.dot(b) / rv;
        // (for a round tube |across| - r: the distance to the wall)
        double score = r * std::abs(std::hypot(x, y) - 1) + std::abs(along);
        if (with_normals && across.norm() > 0) score += r * (1 - std::abs(normals[k].dot(across) / across.norm()));
        if (score < best_score) {
          best_score = score;
          best = {true, i, f, along, x, y};
        }
      }
    }
    if (!best.inside) continue;
    const auto r_old = [&](const TubeCoordinates& c) {
      return (1 - c.f) * old.r[c.segment] + c.f * old.r[c.segment + 1];
    };
    const double rel = std::hypot(best.x, best.y);
    // the tube's region: within 1.6 local radii of the path, fading out by 2.2; beyond an open
    // path's ends (where the data runs on past the last instance's center), a radius past them,
    // fading out by two
    const double w = smoothstep((2.2 - rel) / 0.6) * smoothstep(2 - std::abs(best.along) / r_old(best));
    if (w == 0) continue;
    // the point rebuilt from its coordinates on the new path less the same on the old one (where
    // nothing changed, exactly nothing moves: not the round-off of a point taken apart and rebuilt)
    const auto rebuilt = [&](const Path& path) {
      Vec3 t, n, b;
      path.frame_at(best.segment, best.f, t, n, b);
      const Vec3 foot = (1 - best.f) * path.c[best.segment] + best.f * path.c[best.segment + 1];
      return Vec3(foot + best.along * t + path.at(path.ru, best.segment, best.f) * best.x * n +
                  path.at(path.rv, best.segment, best.f) * best.y * b);
    };
    p += w * (rebuilt(now) - rebuilt(old));
  }
  return out;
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
