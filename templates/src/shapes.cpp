#include "ffit/templates/shapes.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <string>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/pose.h"
#include "ffit/kernel/stop.h"

namespace ffit {

Geometry sample_surface(const Mesh& mesh, const ScanOptions& o) { return sample_surface(to_geometry(mesh), o); }

namespace {

Geometry sample_soup(const Geometry& soup, const ScanOptions& o) {
  std::vector<double> areas;
  areas.reserve(soup.faces.size());
  for (const Face& f : soup.faces) {
    const Vec3 a = to_eigen(soup.points[f[0]]), b = to_eigen(soup.points[f[1]]), c = to_eigen(soup.points[f[2]]);
    areas.push_back(0.5 * (b - a).cross(c - a).norm());
  }
  if (!(std::accumulate(areas.begin(), areas.end(), 0.0) > 0))
    throw InvalidArgument("cannot sample a surface without area");
  std::mt19937_64 rng(o.seed);
  std::discrete_distribution<std::size_t> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Geometry scan;
  scan.points.reserve(o.points);
  if (o.with_normals) scan.normals.reserve(o.points);
  for (std::size_t k = 0; k < o.points; ++k) {
    if ((k & 65535) == 0) throw_if_stop_requested();
    const Face& f = soup.faces[pick(rng)];
    const Vec3 a = to_eigen(soup.points[f[0]]), b = to_eigen(soup.points[f[1]]), c = to_eigen(soup.points[f[2]]);
    double r1 = unit(rng), r2 = unit(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    const Vec3 n = (b - a).cross(c - a).normalized();
    const Vec3 p = a + r1 * (b - a) + r2 * (c - a) + (o.noise > 0 ? o.noise * gauss(rng) : 0.0) * n;
    if (o.missing && o.missing(p)) continue;
    scan.points.push_back(to_point(p));
    if (o.with_normals) scan.normals.push_back(to_vector(n));
  }
  if (o.outlier_fraction > 0) {
    Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    for (const Point& p : soup.points) lo = lo.cwiseMin(to_eigen(p)), hi = hi.cwiseMax(to_eigen(p));
    const Vec3 grow = 0.05 * (hi - lo);
    lo -= grow, hi += grow;
    const auto count = static_cast<std::size_t>(o.outlier_fraction * static_cast<double>(o.points));
    for (std::size_t k = 0; k < count; ++k) {
      const Vec3 p(lo.x() + (hi.x() - lo.x()) * unit(rng), lo.y() + (hi.y() - lo.y()) * unit(rng),
                   lo.z() + (hi.z() - lo.z()) * unit(rng));
      scan.points.push_back(to_point(p));
      if (o.with_normals) scan.normals.push_back(CGAL::NULL_VECTOR);
    }
  }
  return scan;
}

} // namespace

Geometry sample_surface(const Geometry& soup, const ScanOptions& o) {
  // in a frame of the surface where its magnitude would overflow an area (frame.h), scaled back
  const Frame frame = working_frame(soup.points);
  if (frame.identity()) return sample_soup(soup, o);
  ScanOptions local = o;
  local.noise /= frame.scale;
  if (o.missing) local.missing = [&](const Vec3& p) { return o.missing(frame.to_world(p)); };
  Geometry scan = sample_soup(in_frame(soup, frame), local);
  for (Point& p : scan.points) p = to_point(frame.to_world(to_eigen(p)));
  return scan;
}

Geometry sample_template(const FeatureTemplate& tmpl, const ScanOptions& options, int density) {
  return sample_surface(tmpl.digitize(density).inner, options);
}

std::vector<CurveFrame> rotation_minimizing_frames(const std::vector<Vec3>& centers, bool closed) {
  const std::size_t n = centers.size();
  if (n < (closed ? 3u : 2u))
    throw InvalidArgument("a frame along a path needs at least " + std::to_string(closed ? 3 : 2) + " points");
  auto at = [&](std::ptrdiff_t i) -> const Vec3& {
    const auto m = static_cast<std::ptrdiff_t>(n);
    return centers[static_cast<std::size_t>(closed ? (i % m + m) % m : std::clamp<std::ptrdiff_t>(i, 0, m - 1))];
  };
  // tangents by central differences (one-sided at an open path's ends)
  std::vector<Vec3> t(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::ptrdiff_t>(i);
    const Vec3 d = at(k + 1) - at(k - 1);
    if (!(d.norm() > 0)) throw InvalidArgument("a path's consecutive points must differ");
    t[i] = d.normalized();
  }
  // rotation-minimizing frames by double reflection (Wang, Juettler, Zheng and Liu 2008)
  std::vector<Vec3> r(n + 1);
  r[0] = any_perpendicular(t[0]);
  for (std::size_t i = 0; i + 1 <= n - (closed ? 0 : 1); ++i) {
    const std::size_t j = (i + 1) % n;
    const Vec3 v1 = at(static_cast<std::ptrdiff_t>(i) + 1) - centers[i];
    const double c1 = v1.squaredNorm();
    if (!(c1 > 0)) throw InvalidArgument("a path's consecutive points must differ");
    const Vec3 rl = r[i] - (2 / c1) * v1.dot(r[i]) * v1, tl = t[i] - (2 / c1) * v1.dot(t[i]) * v1;
    const Vec3 v2 = t[j] - tl;
    const double c2 = v2.squaredNorm();
    r[i + 1] = (c2 > 1e-300 ? rl - (2 / c2) * v2.dot(rl) * v2 : rl).normalized();
  }
  if (closed) {
    // the frame carried once around comes back turned by phi about t[0]: undo it gradually
    const double phi = std::atan2(t[0].cross(r[0]).dot(r[n]), r[0].dot(r[n]));
    for (std::size_t i = 1; i < n; ++i) {
      const double a = -phi * static_cast<double>(i) / static_cast<double>(n);
      const Vec3 w = t[i].cross(r[i]);
      r[i] = std::cos(a) * r[i] + std::sin(a) * w;
    }
  }
  std::vector<CurveFrame> frames(n);
  for (std::size_t i = 0; i < n; ++i) {
    // r is perpendicular to t up to rounding: make the frame orthonormal
    const Vec3 normal = (r[i] - r[i].dot(t[i]) * t[i]).normalized();
    frames[i] = {t[i], normal, t[i].cross(normal)};
  }
  return frames;
}

Geometry sample_tube_tree(const std::vector<TreeTube>& tubes, const ScanOptions& o) {
  // the distance from p to a polyline
  const auto off = [](const std::vector<Vec3>& c, const Vec3& p) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < c.size(); ++i) {
      const Vec3 d = c[i + 1] - c[i];
      const double t = std::clamp((p - c[i]).dot(d) / d.squaredNorm(), 0.0, 1.0);
      best = std::min(best, (c[i] + t * d - p).norm());
    }
    return best;
  };
  std::vector<double> areas;
  for (const TreeTube& t : tubes) {
    double length = 0;
    for (std::size_t i = 1; i < t.centerline.size(); ++i) length += (t.centerline[i] - t.centerline[i - 1]).norm();
    areas.push_back(2 * M_PI * t.radius * length);
  }
  const double total = std::accumulate(areas.begin(), areas.end(), 0.0);
  Geometry scan;
  for (std::size_t k = 0; k < tubes.size(); ++k) {
    ScanOptions each = o;
    each.points = static_cast<std::size_t>(std::llround(static_cast<double>(o.points) * areas[k] / total));
    each.seed = o.seed + static_cast<unsigned>(k);
    each.missing = [&, k](const Vec3& p) {
      for (std::size_t j = 0; j < tubes.size(); ++j)
        if (j != k && off(tubes[j].centerline, p) < 0.999 * tubes[j].radius) return true;
      return o.missing && o.missing(p);
    };
    const Geometry part = sample_surface(
        sweep_circle(tubes[k].centerline, std::vector<double>(tubes[k].centerline.size(), tubes[k].radius), false, 64),
        each);
    scan.points.insert(scan.points.end(), part.points.begin(), part.points.end());
    scan.normals.insert(scan.normals.end(), part.normals.begin(), part.normals.end());
  }
  return scan;
}

Mesh sweep_circle(const std::vector<Vec3>& centers, const std::vector<double>& radii, bool closed, int around) {
  if (radii.size() != centers.size()) throw InvalidArgument("a swept tube needs one radius per center");
  return sweep_ellipse(centers, radii, radii, std::vector<double>(centers.size(), 0.0), closed, around);
}

Mesh sweep_ellipse(const std::vector<Vec3>& centers, const std::vector<double>& radii_u,
                   const std::vector<double>& radii_v, const std::vector<double>& angles, bool closed, int around) {
  const std::size_t n = centers.size();
  if (n < (closed ? 3u : 2u))
    throw InvalidArgument("a swept tube needs at least " + std::to_string(closed ? 3 : 2) + " centers");
  if (radii_u.size() != n || radii_v.size() != n || angles.size() != n)
    throw InvalidArgument("a swept tube needs one section per center");
  if (around < 3) throw InvalidArgument("a swept tube needs at least 3 vertices around");
  for (std::size_t i = 0; i < n; ++i)
    if (!(radii_u[i] > 0) || !(radii_v[i] > 0) || !std::isfinite(angles[i]))
      throw InvalidArgument("a swept tube's radii must be positive");
  const std::vector<CurveFrame> frames = rotation_minimizing_frames(centers, closed);
  Geometry g;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 major = std::cos(angles[i]) * frames[i].normal + std::sin(angles[i]) * frames[i].binormal;
    const Vec3 minor = frames[i].tangent.cross(major);
    for (int k = 0; k < around; ++k) {
      const double a = 2 * M_PI * k / around;
      g.points.push_back(to_point(centers[i] + radii_u[i] * std::cos(a) * major + radii_v[i] * std::sin(a) * minor));
    }
  }
  const std::size_t rings = closed ? n : n - 1;
  const auto m = static_cast<std::uint32_t>(around);
  for (std::size_t i = 0; i < rings; ++i) {
    const auto base = static_cast<std::uint32_t>(i) * m, next = static_cast<std::uint32_t>((i + 1) % n) * m;
    for (std::uint32_t k = 0; k < m; ++k) {
      const std::uint32_t k1 = (k + 1) % m;
      // (around, along) in this order points away from the axis
      g.faces.push_back({base + k, base + k1, next + k1});
      g.faces.push_back({base + k, next + k1, next + k});
    }
  }
  return to_mesh(g);
}

Mesh height_field(const std::function<double(double, double)>& z, double x0, double x1, double y0, double y1, int nx,
                  int ny) {
  if (nx < 2 || ny < 2 || !(x1 > x0) || !(y1 > y0))
    throw InvalidArgument("a height field needs a non-empty rectangle and at least 2 x 2 vertices");
  Geometry g;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + (x1 - x0) * i / (nx - 1), y = y0 + (y1 - y0) * j / (ny - 1);
      g.points.emplace_back(x, y, z(x, y));
    }
  const auto at = [nx](int i, int j) { return static_cast<std::uint32_t>(j * nx + i); };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      g.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      g.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return to_mesh(g);
}

std::vector<Vec3> helix_centerline(double radius, double pitch, double turns, int n) {
  std::vector<Vec3> c;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * turns * i / std::max(n - 1, 1);
    c.emplace_back(radius * std::cos(a), radius * std::sin(a), pitch * a / (2 * M_PI));
  }
  return c;
}

std::vector<Vec3> figure_eight_centerline(double size, double lift, int n) {
  std::vector<Vec3> c;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    c.emplace_back(size * std::sin(a), size * std::sin(a) * std::cos(a), lift * std::cos(a) / 2);
  }
  return c;
}

} // namespace ffit
