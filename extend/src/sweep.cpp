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
#include "ffit/kernel/frame.h"
#include "ffit/kernel/pose.h"
#include "ffit/templates/kind.h"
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
      const std::size_t a = i * m + k, b = ((i + 1) % rows) * m + k, a1 = i * m + (k + 1) % m,
                        b1 = ((i + 1) % rows) * m + (k + 1) % m;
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

namespace {
Mesh swept_branch(const Track& track, const SweepOptions& o);
} // namespace

namespace {

Mesh swept_tree(const Track& track, const SweepOptions& o) {
  if (track.branches.size() <= 1) return swept_branch(track, o);
  // a tree: every branch swept on its own, the pieces in one mesh
  Mesh out;
  for (const TrackBranch& b : track.branches) {
    if (b.steps.size() < 2) continue;
    Track one = track;
    one.steps = b.steps, one.closed = false, one.branches.clear(), one.junctions.clear();
    const Mesh piece = swept_branch(one, o);
    out.join(piece);
  }
  return out;
}

} // namespace

Mesh swept_surface(const Track& track, const SweepOptions& o) {
  // swept in a frame of its centers where their magnitude would overflow a square (frame.h)
  std::vector<Vec3> centers;
  for (const TrackStep& s : track.steps) centers.push_back(s.center);
  for (const TrackBranch& b : track.branches)
    for (const TrackStep& s : b.steps) centers.push_back(s.center);
  const Frame frame = working_frame(centers);
  if (frame.identity()) return swept_tree(track, o);
  Mesh out = swept_tree(to_frame(track, frame.offset, frame.scale), o);
  for (const auto v : out.vertices()) out.point(v) = to_point(frame.to_world(to_eigen(out.point(v))));
  return out;
}

namespace {
Mesh swept_branch(const Track& track, const SweepOptions& o) {
  const std::size_t n = track.steps.size();
  if (n < (track.closed ? 3u : 2u))
    throw InvalidArgument("a swept surface needs at least " + std::to_string(track.closed ? 3 : 2) + " steps");
  if (o.per_step < 1 || o.around < 3 || o.across < 2 || !(o.extent > 0))
    throw InvalidArgument("swept surface: bad sampling options");
  const TrackPath path = track_path(track, o.per_step);
  const std::size_t count = path.size();
  const std::vector<Vec3>& centers = path.centers;
  const std::vector<CurveFrame>& frames = path.frames;

  // every cross-section from the instance of the interpolated parameters there: its axis the
  // path's tangent, its normal the interpolated one (a tube's: its section's major axis; or, for
  // a round tube, which turns freely about its axis, the rotation-minimizing frame's), its
  // section's samples evaluated on it
  const FeatureTemplate& first = *track.steps.front().instance;
  const TemplateKind& kind = first.kind();
  // a tube's sections turn with the frames while every one is round, else with the fitted axes
  bool free = kind.turns_freely();
  for (const TrackStep& s : track.steps) free = free && kind.turns_freely(*s.instance);
  std::vector<Point> points;
  std::vector<std::array<std::size_t, 3>> faces;
  std::size_t width = 0;
  bool closed_section = false;
  std::vector<Vec3> section_points;
  for (std::size_t i = 0; i < count; ++i) {
    const Vec3 t = frames[i].tangent;
    const Vec3 n = free ? frames[i].binormal : path.normals[i];
    const Pose pose = Pose::from_axes(centers[i], n - n.dot(t) * t, t);
    Patch patch;
    if (const Patch* p = first.base_patch()) patch = *p;
    patch.center = centers[i], patch.reference = t;
    if (!first.base_patch()) patch.length_x = track.step > 0 ? track.step : 1.0;
    const std::unique_ptr<FeatureTemplate> instance = kind.make(pose, path.intrinsics[i], patch);
    const Section section =
        kind.section(*instance, kind.turns_freely() || !first.base_patch() ? o.around : o.across, o.extent);
    instance->points(section.samples, section_points);
    for (const Vec3& p : section_points) points.push_back(to_point(p));
    width = section.samples.size(), closed_section = section.closed;
  }
  join_rows(count, width, track.closed, closed_section, false, faces);
  // PMP makes the soup one consistently oriented surface (a no-op for the faces above unless the
  // path folds back on itself) and builds the mesh; a closed ring that bounds a volume faces out.
  PMP::orient_polygon_soup(points, faces);
  Mesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, faces, mesh);
  if (CGAL::is_closed(mesh) && !PMP::is_outward_oriented(mesh)) PMP::reverse_face_orientations(mesh);
  return mesh;
}
} // namespace

} // namespace ffit
