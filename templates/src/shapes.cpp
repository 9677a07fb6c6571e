#include "ffit/templates/shapes.h"

#include <random>

#include "ffit/kernel/error.h"

namespace ffit {

Geometry sample_surface(const Mesh& mesh, const ScanOptions& o) {
  const Geometry soup = to_geometry(mesh);
  std::vector<double> areas;
  areas.reserve(soup.faces.size());
  for (const Face& f : soup.faces) {
    const Vec3 a = to_eigen(soup.points[f[0]]), b = to_eigen(soup.points[f[1]]), c = to_eigen(soup.points[f[2]]);
    areas.push_back(0.5 * (b - a).cross(c - a).norm());
  }
  if (areas.empty()) throw InvalidArgument("cannot sample a mesh without faces");
  std::mt19937_64 rng(o.seed);
  std::discrete_distribution<std::size_t> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> gauss(0.0, 1.0);
  Geometry scan;
  for (std::size_t k = 0; k < o.points; ++k) {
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

Geometry sample_template(const FeatureTemplate& tmpl, const ScanOptions& options, int density) {
  return sample_surface(tmpl.digitize(density).inner, options);
}

} // namespace ffit
