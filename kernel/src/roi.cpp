#include "ffit/kernel/roi.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <sstream>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"

namespace ffit {
namespace {

std::vector<double> parse_numbers(const std::string& roi, const std::string& list, const std::string& name) {
  std::vector<double> values;
  std::size_t at = 0;
  for (;;) { // every item, the empty one after a trailing comma too
    const std::size_t comma = list.find(',', at);
    const std::string item = list.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    double value = 0;
    if (!parse_decimal(item, value))
      throw InvalidArgument(name + " '" + roi + "': " +
                            (item.empty() ? std::string("an empty number (a comma too many?)")
                                          : "'" + item + "' is not a finite number"));
    values.push_back(value);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return values;
}

} // namespace

bool Roi::contains(const Vec3& p) const {
  switch (kind) {
    case Kind::all:
      return true;
    case Kind::sphere:
      return safe_distance(p, center) <= radius; // no square to overflow at 1e300
    case Kind::box:
      return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  return false;
}

Roi Roi::parse(const std::string& text, const std::string& name) {
  const std::size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  if (colon == std::string::npos || (kind != "sphere" && kind != "box"))
    throw InvalidArgument(name + " '" + text + "': expected sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
  const std::vector<double> v = parse_numbers(text, text.substr(colon + 1), name);
  Roi roi;
  if (kind == "sphere") {
    if (v.size() != 4) throw InvalidArgument(name + " '" + text + "': a sphere takes 4 numbers X,Y,Z,R");
    if (v[3] <= 0) throw InvalidArgument(name + " '" + text + "': the radius must be positive");
    roi.kind = Kind::sphere;
    roi.center = Vec3(v[0], v[1], v[2]);
    roi.radius = v[3];
  } else {
    if (v.size() != 6)
      throw InvalidArgument(name + " '" + text + "': a box takes 6 numbers XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
    roi.kind = Kind::box;
    roi.min = Vec3(v[0], v[1], v[2]);
    roi.max = Vec3(v[3], v[4], v[5]);
    if ((roi.min.array() > roi.max.array()).any())
      throw InvalidArgument(name + " '" + text + "': a minimum exceeds its maximum");
  }
  return roi;
}

namespace {

// Whether a triangle's bounding box meets the region's (a superset of the faces that meet it;
// their samples are kept only inside it).
bool may_meet(const Roi& roi, const Vec3& a, const Vec3& b, const Vec3& c) {
  if (roi.kind == Roi::Kind::all) return true;
  const Vec3 lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
  const Vec3 rlo = roi.kind == Roi::Kind::sphere ? Vec3(roi.center - Vec3::Constant(roi.radius)) : roi.min;
  const Vec3 rhi = roi.kind == Roi::Kind::sphere ? Vec3(roi.center + Vec3::Constant(roi.radius)) : roi.max;
  return (lo.array() <= rhi.array()).all() && (hi.array() >= rlo.array()).all();
}

// A face's own generator: splitmix64 of its index.
struct FaceRandom {
  std::uint64_t state;
  double next() {
    std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
  }
};

// A triangle soup under construction: three new corners a triangle (the distances need no sharing).
void add_triangle(Geometry& g, const Vec3& a, const Vec3& b, const Vec3& c, double& area) {
  const double t = 0.5 * (b - a).cross(c - a).norm();
  if (!(t > 0) || !std::isfinite(t)) return;
  const auto base = static_cast<std::uint32_t>(g.points.size());
  g.points.push_back(to_point(a)), g.points.push_back(to_point(b)), g.points.push_back(to_point(c));
  g.faces.push_back(Face{base, base + 1, base + 2});
  area += t;
}

// The part of a triangle inside a box: the polygon clipped by its six planes (Sutherland and
// Hodgman), in a fan of triangles.
void clip_to_box(Geometry& g, const Roi& roi, const Vec3& a, const Vec3& b, const Vec3& c, double& area) {
  std::vector<Vec3> polygon{a, b, c}, next;
  for (int axis = 0; axis < 3 && polygon.size() >= 3; ++axis)
    for (int side = 0; side < 2 && polygon.size() >= 3; ++side) {
      // inside: sign * (p[axis] - bound) <= 0
      const double bound = side == 0 ? roi.max[axis] : roi.min[axis], sign = side == 0 ? 1 : -1;
      next.clear();
      for (std::size_t i = 0; i < polygon.size(); ++i) {
        const Vec3& p = polygon[i];
        const Vec3& q = polygon[(i + 1) % polygon.size()];
        const double dp = sign * (p[axis] - bound), dq = sign * (q[axis] - bound);
        if (dp <= 0) next.push_back(p);
        if ((dp < 0 && dq > 0) || (dp > 0 && dq < 0)) {
          Vec3 x = p + (dp / (dp - dq)) * (q - p);
          x[axis] = bound; // on the plane, not a rounding off it
          next.push_back(x);
        }
      }
      polygon.swap(next);
    }
  for (std::size_t i = 2; i < polygon.size(); ++i) add_triangle(g, polygon[0], polygon[i - 1], polygon[i], area);
}

// The part of a triangle inside a sphere: a triangle inside is kept, one outside left, one that
// crosses the sphere split in four until its sides are below `tolerance` (then kept where its
// centroid is inside). The surface so kept differs from the exact cut by less than `tolerance`
// along the sphere.
void clip_to_sphere(Geometry& g, const Roi& roi, const Vec3& a, const Vec3& b, const Vec3& c, double tolerance,
                    int depth, double& area) {
  const bool ia = roi.contains(a), ib = roi.contains(b), ic = roi.contains(c);
  if (ia && ib && ic) return add_triangle(g, a, b, c, area); // a sphere is convex
  const Vec3 m = (a + b + c) / 3;
  const double reach = std::max({(a - m).norm(), (b - m).norm(), (c - m).norm()});
  if ((m - roi.center).norm() > roi.radius + reach) return; // its bounding sphere is outside
  const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  if (longest <= tolerance || depth >= 12) {
    if (roi.contains(m)) add_triangle(g, a, b, c, area);
    return;
  }
  const Vec3 ab = 0.5 * (a + b), bc = 0.5 * (b + c), ca = 0.5 * (c + a);
  clip_to_sphere(g, roi, a, ab, ca, tolerance, depth + 1, area);
  clip_to_sphere(g, roi, ab, b, bc, tolerance, depth + 1, area);
  clip_to_sphere(g, roi, ca, bc, c, tolerance, depth + 1, area);
  clip_to_sphere(g, roi, ab, bc, ca, tolerance, depth + 1, area);
}

} // namespace

Geometry region_of(const Geometry& input, const Roi& roi, const std::string& source, std::size_t target,
                   RegionSampling* how, Geometry* surface) {
  RegionSampling info;
  if (surface) *surface = Geometry{};
  if (input.faces.empty()) {
    Geometry g = select_region(input, roi, source);
    info.vertices = g.points.size();
    if (how) *how = info;
    return g;
  }
  std::size_t inside = 0;
  for (const Point& p : input.points) inside += roi.contains(to_eigen(p));
  std::vector<std::size_t> meeting;
  for (std::size_t f = 0; f < input.faces.size(); ++f) {
    const Face& t = input.faces[f];
    const Vec3 a = to_eigen(input.points[t[0]]), b = to_eigen(input.points[t[1]]), c = to_eigen(input.points[t[2]]);
    if (!may_meet(roi, a, b, c)) continue;
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (!(area > 0) || !std::isfinite(area)) continue;
    meeting.push_back(f);
    info.area += area;
  }
  info.vertices = inside;
  info.faces = meeting.size();
  if (surface) {
    // a sphere cuts to a tenth of the samples' spacing (its pieces along the cut are that small)
    const double tolerance = 0.1 * std::sqrt(info.area / static_cast<double>(std::max<std::size_t>(target, 1)));
    for (std::size_t f : meeting) {
      const Face& t = input.faces[f];
      const Vec3 a = to_eigen(input.points[t[0]]), b = to_eigen(input.points[t[1]]), c = to_eigen(input.points[t[2]]);
      if (roi.kind == Roi::Kind::box)
        clip_to_box(*surface, roi, a, b, c, info.surface_area);
      else if (roi.kind == Roi::Kind::sphere)
        clip_to_sphere(*surface, roi, a, b, c, tolerance, 0, info.surface_area);
      else
        add_triangle(*surface, a, b, c, info.surface_area);
    }
    info.surface_faces = surface->faces.size();
  }
  if (inside >= target / 2 || !(info.area > 0)) { // dense enough: the vertices are the surface's sample
    info.method = "vertices";
    Geometry g = select_region(input, roi, source);
    if (how) *how = info;
    return g;
  }
  info.method = "area";
  Geometry g;
  const bool normals = input.has_normals();
  for (std::size_t i = 0; i < input.points.size(); ++i)
    if (roi.contains(to_eigen(input.points[i]))) {
      g.points.push_back(input.points[i]);
      if (normals) g.normals.push_back(input.normals[i]);
    }
  const double density = static_cast<double>(target) / info.area;
  for (std::size_t f : meeting) {
    const Face& t = input.faces[f];
    const Vec3 a = to_eigen(input.points[t[0]]), b = to_eigen(input.points[t[1]]), c = to_eigen(input.points[t[2]]);
    const Vec3 cross = (b - a).cross(c - a);
    const Vec3 n = cross.normalized();
    FaceRandom random{static_cast<std::uint64_t>(f) * 0x2545f4914f6cdd1dull + 1};
    const double expected = density * 0.5 * cross.norm();
    const auto count = static_cast<std::size_t>(std::floor(expected + random.next()));
    for (std::size_t k = 0; k < count; ++k) {
      double u = random.next(), v = random.next();
      if (u + v > 1) u = 1 - u, v = 1 - v;
      const Vec3 p = a + u * (b - a) + v * (c - a);
      if (!roi.contains(p)) continue;
      g.points.push_back(to_point(p));
      if (normals) g.normals.push_back(to_vector(n));
      ++info.samples;
    }
  }
  if (g.points.size() < min_region_points)
    throw InvalidInput(source, (roi.kind == Roi::Kind::all ? "the region holds " : "the region of interest selects ") +
                                   std::to_string(g.points.size()) + (g.points.size() == 1 ? " point" : " points") +
                                   "; at least " + std::to_string(min_region_points) + " are needed");
  if (how) *how = info;
  return g;
}

Geometry select_region(const Geometry& geometry, const Roi& roi, const std::string& source,
                       std::vector<std::size_t>* indices) {
  constexpr std::uint32_t unselected = 0xffffffffu;
  std::vector<std::uint32_t> remap(geometry.points.size(), unselected);
  Geometry region;
  if (indices) indices->clear();
  for (std::size_t i = 0; i < geometry.points.size(); ++i) {
    if (!roi.contains(to_eigen(geometry.points[i]))) continue;
    remap[i] = static_cast<std::uint32_t>(region.points.size());
    region.points.push_back(geometry.points[i]);
    if (geometry.has_normals()) region.normals.push_back(geometry.normals[i]);
    if (indices) indices->push_back(i);
  }
  if (region.points.size() < min_region_points)
    throw InvalidInput(source, (roi.kind == Roi::Kind::all ? "the region holds " : "the region of interest selects ") +
                                   std::to_string(region.points.size()) +
                                   (region.points.size() == 1 ? " point" : " points") + "; at least " +
                                   std::to_string(min_region_points) + " are needed");
  for (const Face& f : geometry.faces) {
    const Face g{remap[f[0]], remap[f[1]], remap[f[2]]};
    if (g[0] != unselected && g[1] != unselected && g[2] != unselected) region.faces.push_back(g);
  }
  return region;
}

} // namespace ffit
