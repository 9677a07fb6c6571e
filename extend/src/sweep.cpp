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

#include "ffit/extend/path.h"
#include "ffit/kernel/error.h"
#include "ffit/templates/shapes.h"

namespace ffit {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;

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
  const TrackPath path = track_path(track, o.per_step);
  const std::size_t count = path.size();
  const std::vector<Vec3>& centers = path.centers;
  const std::vector<CurveFrame>& frames = path.frames;

  std::vector<Point> points;
  std::vector<std::array<std::size_t, 3>> faces;
  if (track.type == TemplateType::ridge) {
    // the strip across the ridge: v = n x t, the profile h phi(y / w) along n
    for (std::size_t i = 0; i < count; ++i) {
      const Vec3 t = frames[i].tangent;
      const Vec3 nrm = path.normals[i];
      const Vec3 v = nrm.cross(t);
      const double h = path.heights[i], w = path.radii[i];
      for (int k = 0; k < o.across; ++k) {
        const double y = o.extent * w * (-1 + 2.0 * k / (o.across - 1));
        points.push_back(to_point(centers[i] + y * v + h * profile(y / w) * nrm));
      }
    }
    // along x across = t x v = n: faces along the normal
    join_rows(count, static_cast<std::size_t>(o.across), track.closed, false, false, faces);
  } else {
    for (std::size_t i = 0; i < count; ++i)
      for (int k = 0; k < o.around; ++k) {
        const double a = 2 * M_PI * k / o.around;
        points.push_back(to_point(centers[i] + path.radii[i] * (std::cos(a) * frames[i].normal + std::sin(a) * frames[i].binormal)));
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
