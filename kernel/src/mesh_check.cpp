#include "ffit/kernel/mesh_check.h"

#include <iterator>
#include <utility>
#include <vector>

#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/shape_predicates.h>

namespace ffit {

SurfaceCheck check_surface(const Mesh& mesh) {
  namespace PMP = CGAL::Polygon_mesh_processing;
  SurfaceCheck check;
  check.valid = mesh.is_valid(false);
  for (Mesh::Face_index f : mesh.faces())
    if (PMP::is_degenerate_triangle_face(f, mesh)) ++check.degenerate_faces;
  // Epick's predicates are exact (interval filter, then GMP on failure): these are exact decisions.
  std::vector<std::pair<Mesh::Face_index, Mesh::Face_index>> pairs;
  PMP::self_intersections(mesh, std::back_inserter(pairs));
  check.self_intersections = pairs.size();
  for (const auto& [f, g] : pairs)
    check.intersecting_faces.push_back({static_cast<std::size_t>(f), static_cast<std::size_t>(g)});
  std::vector<Mesh::Halfedge_index> loops;
  PMP::extract_boundary_cycles(mesh, std::back_inserter(loops));
  check.boundary_loops = loops.size();
  if (check.valid && check.closed() && !CGAL::is_empty(mesh)) check.outward_oriented = PMP::is_outward_oriented(mesh);
  return check;
}

} // namespace ffit
