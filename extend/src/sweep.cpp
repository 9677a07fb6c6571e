// Swept surfaces of tracks: B-spline interpolation of the instances, cross-sections along it, a
// polygon soup that CGAL's Polygon Mesh Processing orients and turns into a Surface_mesh.
#include "ffit/extend/sweep.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>

#include "ffit/extend/bspline.h"
#include "ffit/kernel/error.h"
#include "ffit/templates/shapes.h"

namespace ffit {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;

// One row per quantity the spline carries: a tube's center and radius, a ridge's center, normal,
// height and half-width.
Eigen::VectorXd state_of(TemplateType type, const TrackStep& s) {
  Eigen::VectorXd q(type == TemplateType::ridge ? 8 : 4);
  if (type == TemplateType::ridge)
    q << s.center, s.normal, s.height, s.half_width;
  else
    q << s.center, s.radius;
  return q;
}

// `count` states evenly spread in the spline's parameter along the track (closed: a periodic
// stretch of the ring, the first state not repeated at the end). A closed track is interpolated
// with three instances wrapped on either side, so the spline is smooth across the seam.
std::vector<Eigen::VectorXd> sample_states(const Track& track, std::size_t count) {
  const std::size_t n = track.steps.size();
  const std::size_t wrap = track.closed ? std::min<std::size_t>(3, n) : 0;
  const auto columns = static_cast<Eigen::Index>(n + 2 * wrap + (track.closed ? 1 : 0));
  Eigen::MatrixXd P(state_of(track.type, track.steps[0]).size(), columns);
  for (Eigen::Index j = 0; j < columns; ++j) {
    const auto i = static_cast<std::ptrdiff_t>(j) - static_cast<std::ptrdiff_t>(wrap);
    const auto m = static_cast<std::ptrdiff_t>(n);
    P.col(j) = state_of(track.type, track.steps[static_cast<std::size_t>(((i % m) + m) % m)]);
  }
  const BSplineCurve spline(P, 3);
  const double u0 = spline.parameters()[static_cast<Eigen::Index>(wrap)];
  const double u1 = spline.parameters()[static_cast<Eigen::Index>(wrap + n - (track.closed ? 0 : 1))];
  std::vector<Eigen::VectorXd> out;
  const std::size_t intervals = track.closed ? count : count - 1;
  for (std::size_t k = 0; k < count; ++k) out.push_back(spline.point(u0 + (u1 - u0) * static_cast<double>(k) / static_cast<double>(intervals)));
  return out;
}

// Joins rows of `m` vertices, row i to row i + 1 (and the last to the first when `closed_rows`),
// column k to k + 1 (and the last to the first when `closed_columns`), two triangles a quad
// facing along (next row) x (next column), or the other way when `flip`.
void join_rows(std::size_t rows, std::size_t m, bool closed_rows, bool closed_columns, bool flip,
               std::vector<std::array<std::size_t, 3>>& faces) {
  const std::size_t row_pairs = closed_rows ? rows : rows - 1, column_pairs = closed_columns ? m : m - 1;
  for (std::size_t i = 0; i < row_pairs; ++i)
    for (std::size_t k = 0; k < column_pairs; ++k) {
      const std::size_t a = i * m + k, b = ((i + 1) % rows) * m + k, a1 = i * m + (k + 1) % m, b1 = ((i + 1) % rows) * m + (k + 1) % m;
      if (flip) {
        faces.push_back({a, b1, b});
        faces.push_back({a, a1, b1});
      } else {
        faces.push_back({a, b, b1});
        faces.push_back({a, b1, a1});
      }
    }
}

} // namespace

Mesh swept_surface(const Track& track, const SweepOptions& o) {
  const std::size_t n = track.steps.size();
  if (n < (track.closed ? 3u : 2u)) throw InvalidArgument("a swept surface needs at least " + std::to_string(track.closed ? 3 : 2) + " steps");
  if (o.per_step < 1 || o.around < 3 || o.across < 2 || !(o.extent > 0)) throw InvalidArgument("swept surface: bad sampling options");
  const std::size_t count = static_cast<std::size_t>(o.per_step) * (track.closed ? n : n - 1) + (track.closed ? 0 : 1);
  const std::vector<Eigen::VectorXd> states = sample_states(track, count);
  std::vector<Vec3> centers;
  for (const Eigen::VectorXd& q : states) centers.push_back(q.head<3>());
  const std::vector<CurveFrame> frames = rotation_minimizing_frames(centers, track.closed);

  std::vector<Point> points;
  std::vector<std::array<std::size_t, 3>> faces;
  if (track.type == TemplateType::ridge) {
    // the strip across the ridge: v = n x t, the profile h phi(y / w) along n
    for (std::size_t i = 0; i < count; ++i) {
      const Vec3 t = frames[i].tangent;
      const Vec3 nrm = (states[i].segment<3>(3) - states[i].segment<3>(3).dot(t) * t).normalized();
      const Vec3 v = nrm.cross(t);
      const double h = states[i][6], w = states[i][7];
      for (int k = 0; k < o.across; ++k) {
        const double y = o.extent * w * (-1 + 2.0 * k / (o.across - 1));
        const double s = 1 - (y / w) * (y / w);
        points.push_back(to_point(centers[i] + y * v + (std::abs(y) < w ? h * s * s * s : 0.0) * nrm));
      }
    }
    // along x across = t x v = n: faces along the normal
    join_rows(count, static_cast<std::size_t>(o.across), track.closed, false, false, faces);
  } else {
    for (std::size_t i = 0; i < count; ++i)
      for (int k = 0; k < o.around; ++k) {
        const double a = 2 * M_PI * k / o.around;
        points.push_back(to_point(centers[i] + states[i][3] * (std::cos(a) * frames[i].normal + std::sin(a) * frames[i].binormal)));
      }
    // along x around = t x (t x radial) = -radial: flipped, the faces point away from the axis
    join_rows(count, static_cast<std::size_t>(o.around), track.closed, true, true, faces);
  }
  // PMP makes the soup one consistently oriented surface (a no-op for the faces above unless the
  // path folds back on itself) and builds the mesh; a closed ring that bounds a volume faces out.
  PMP::orient_polygon_soup(points, faces);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, faces, mesh);
  if (CGAL::is_closed(mesh) && !PMP::is_outward_oriented(mesh)) PMP::reverse_face_orientations(mesh);
  return mesh;
}

} // namespace ffit
