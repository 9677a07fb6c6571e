/// \file
/// The concrete types of ffit, named once: the CGAL kernels, points, meshes, the scan geometry
/// container, and the conversions between CGAL and Eigen. No other folder repeats these typedefs.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace ffit {

/// The kernel of all numeric work: double constructions, exact (filtered, GMP-backed) predicates.
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;

/// A point of a scan or mesh (double coordinates).
using Point = Kernel::Point_3;
/// A vector, a normal.
using Vector = Kernel::Vector_3;
/// A triangle of three points.
using Triangle = Kernel::Triangle_3;
/// Templates are digitized into this mesh type (halfedge data structure, consistently oriented).
using Mesh = CGAL::Surface_mesh<Point>;

/// The numeric code's vector (Eigen).
using Vec3 = Eigen::Vector3d;
/// The numeric code's 3 x 3 matrix (Eigen).
using Mat3 = Eigen::Matrix3d;

/// A triangle as three vertex indices into a point array.
using Face = std::array<std::uint32_t, 3>;

/// A CGAL point as an Eigen vector.
inline Vec3 to_eigen(const Point& p) { return {p.x(), p.y(), p.z()}; }
/// A CGAL vector as an Eigen vector.
inline Vec3 to_eigen(const Vector& v) { return {v.x(), v.y(), v.z()}; }
/// An Eigen vector as a CGAL point.
inline Point to_point(const Vec3& v) { return {v.x(), v.y(), v.z()}; }
/// An Eigen vector as a CGAL vector.
inline Vector to_vector(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

/// Scan geometry as read from a file: a point set, or a triangle soup when `faces` is not empty.
/// Vertex order and face order are those of the file (a deformed scan is written back in the
/// same order). A soup may be non-manifold or non-orientable; nothing here requires a halfedge
/// structure.
struct Geometry {
  std::vector<Point> points;   ///< positions, in the file's units
  std::vector<Vector> normals; ///< empty, or one unit normal per point (file normals, or vertex
                               ///< normals of the faces, area-weighted, oriented as the faces are)
  std::vector<Face> faces;     ///< triangles; empty for a point set

  /// It has faces.
  bool is_mesh() const { return !faces.empty(); }
  /// It has one normal per point.
  bool has_normals() const { return !normals.empty() && normals.size() == points.size(); }
  /// The number of points.
  std::size_t size() const { return points.size(); }
};

/// The triangles of a mesh as a soup, vertices in the mesh's index order.
/// \throw InvalidInput for a face that is not a triangle (none is dropped).
Geometry to_geometry(const Mesh& mesh);

/// A halfedge mesh built from a soup that is already an oriented manifold (as every digitized
/// template and every mesh ffit writes is). \throw InvalidInput when it is not.
Mesh to_mesh(const Geometry& geometry);

/// Whether a soup has a face with an area (corners not collinear, an exact predicate): a mesh
/// of only degenerate faces is measured as its vertices, a template shrunk to nothing has none.
bool has_area(const Geometry& geometry);

/// Axis-aligned bounding box diagonal length (0 for fewer than two distinct points).
double bounding_diagonal(const std::vector<Point>& points);

/// A fingerprint of a geometry's points and faces (64-bit FNV-1a of their values, as 16 hex
/// digits): equal for the same scan under another name or format, different for another scan.
std::string fingerprint(const Geometry& geometry);

/// Per-vertex normals of a soup: the area-weighted sum of incident face normals, normalized
/// (a zero vector for a vertex used by no face or only by degenerate faces), formed in units of
/// the longest edge so that no product overflows or underflows at any size.
std::vector<Vector> vertex_normals(const std::vector<Point>& points, const std::vector<Face>& faces);

} // namespace ffit
