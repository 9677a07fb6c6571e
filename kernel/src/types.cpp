#include "ffit/kernel/types.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include "ffit/kernel/error.h"

namespace ffit {

Geometry to_geometry(const Mesh& mesh) {
  Geometry g;
  g.points.reserve(mesh.number_of_vertices());
  std::vector<std::uint32_t> index(mesh.num_vertices(), 0);
  std::uint32_t next = 0;
  for (Mesh::Vertex_index v : mesh.vertices()) {
    index[v.idx()] = next++;
    g.points.push_back(mesh.point(v));
  }
  g.faces.reserve(mesh.number_of_faces());
  for (Mesh::Face_index f : mesh.faces()) {
    Face face{};
    int k = 0;
    for (Mesh::Vertex_index v : vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k < 3) face[k] = index[v.idx()];
      ++k;
    }
    if (k != 3)
      throw InvalidInput(
          "the mesh",
          "face " + std::to_string(f.idx()) + " has " + std::to_string(k) +
              " vertices: ffit takes triangles (CGAL::Polygon_mesh_processing::triangulate_faces makes them)");
    g.faces.push_back(face);
  }
  g.normals = vertex_normals(g.points, g.faces);
  return g;
}

Mesh to_mesh(const Geometry& geometry) {
  Mesh mesh;
  mesh.reserve(static_cast<Mesh::size_type>(geometry.points.size()), 0,
               static_cast<Mesh::size_type>(geometry.faces.size()));
  for (const Point& p : geometry.points) mesh.add_vertex(p);
  for (std::size_t i = 0; i < geometry.faces.size(); ++i) {
    const Face& f = geometry.faces[i];
    const Mesh::Face_index added =
        mesh.add_face(Mesh::Vertex_index(f[0]), Mesh::Vertex_index(f[1]), Mesh::Vertex_index(f[2]));
    if (added == Mesh::null_face())
      throw InvalidInput("",
                         "face " + std::to_string(i) + " makes the surface non-manifold or inconsistently oriented");
  }
  return mesh;
}

bool has_area(const Geometry& g) {
  return std::any_of(g.faces.begin(), g.faces.end(),
                     [&](const Face& f) { return !CGAL::collinear(g.points[f[0]], g.points[f[1]], g.points[f[2]]); });
}

double bounding_diagonal(const std::vector<Point>& points) {
  if (points.empty()) return 0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 hi = -lo;
  for (const Point& p : points) {
    lo = lo.cwiseMin(to_eigen(p));
    hi = hi.cwiseMax(to_eigen(p));
  }
  return (hi - lo).norm();
}

std::vector<Vector> vertex_normals(const std::vector<Point>& points, const std::vector<Face>& faces) {
  // edges in units of the longest edge component: a cross product of coordinates near 1e200 (or
  // 1e-200) would overflow (underflow), leaving a zero normal
  double unit = 0;
  for (const Face& f : faces)
    for (int k = 0; k < 3; ++k) {
      const Vec3 e = to_eigen(points[f[(k + 1) % 3]]) - to_eigen(points[f[k]]);
      if (e.allFinite()) unit = std::max(unit, e.cwiseAbs().maxCoeff());
    }
  if (!(unit > 0)) unit = 1;
  std::vector<Vec3> sum(points.size(), Vec3::Zero());
  for (const Face& f : faces) {
    const Vec3 a = to_eigen(points[f[0]]), b = to_eigen(points[f[1]]), c = to_eigen(points[f[2]]);
    const Vec3 n = ((b - a) / unit).cross((c - a) / unit); // length = twice the area: area weighting
    if (!n.allFinite()) continue;
    for (std::uint32_t v : f) sum[v] += n;
  }
  std::vector<Vector> normals(points.size(), CGAL::NULL_VECTOR);
  for (std::size_t i = 0; i < sum.size(); ++i) {
    const double m = sum[i].cwiseAbs().maxCoeff();
    if (m > 0 && std::isfinite(m)) normals[i] = to_vector((sum[i] / m).normalized());
  }
  return normals;
}

std::string fingerprint(const Geometry& g) {
  std::uint64_t h = 1469598103934665603ull;
  const auto mix = [&](std::uint64_t v) {
    for (int k = 0; k < 8; ++k) {
      h ^= (v >> (8 * k)) & 0xff;
      h *= 1099511628211ull;
    }
  };
  mix(g.points.size());
  for (const Point& p : g.points)
    for (int k = 0; k < 3; ++k) {
      const double x = p[k] + 0.0; // -0 and 0 alike
      std::uint64_t bits = 0;
      std::memcpy(&bits, &x, sizeof bits);
      mix(bits);
    }
  mix(g.faces.size());
  for (const Face& f : g.faces)
    mix((static_cast<std::uint64_t>(f[0]) << 32) ^ (static_cast<std::uint64_t>(f[1]) << 16) ^ f[2]);
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(h));
  return text;
}

} // namespace ffit
