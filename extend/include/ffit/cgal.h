/// \file
/// ffit in CGAL's conventions: entry points that take any range of points with its property maps
/// and CGAL's named parameters (`CGAL::parameters::point_map(...).normal_map(...)`, a
/// `Point_set_3`'s own maps, `callback(...)`), any FaceGraph with its vertex point map, on any
/// Cartesian kernel (converted to ffit's doubles once, at the boundary), and results back as the
/// kernel's `Point_3`, `Vector_3`, `Plane_3`, `Line_3` and `Surface_mesh`.
///
/// The named parameters read: `point_map` and `normal_map` (a range; default: the identity and
/// none), `vertex_point_map` (a graph; default: its internal one), `callback` (a call's
/// progress and stop, `CallControl::callback`: it overrides the options' own). The algorithms'
/// options stay ffit's structs (`RecognizeOptions`, `FitOptions`, `TrackOptions`), given beside.
///
///     CGAL::Point_set_3<K::Point_3> points = ...;                 // with normals, or without
///     const ffit::Recognition r = ffit::cgal::recognize(points);  // its maps found by themselves
///     const K::Plane_3 base = ffit::cgal::base_plane<K>(*r.candidates[0].fitted);
///
/// Header only: the templates are instantiated in the application's own sources, with its kernel.
#pragma once

#include <cstdint>
#include <functional>
#include <iterator>
#include <string>
#include <unordered_map>
#include <vector>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/number_utils.h>

#include "ffit/extend/deform.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/templates/parameters.h"

namespace ffit::cgal {

namespace internal {

/// A point or vector of any Cartesian kernel as ffit's doubles (for this header's own use).
template <class P>
Vec3 as_vec3(const P& p) {
  return Vec3(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
}

/// The named parameters' callback, or `otherwise` where none is given (for this header's own use).
template <class NamedParameters>
std::function<bool(double)> callback_of(const NamedParameters& np, const std::function<bool(double)>& otherwise) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  return choose_parameter(get_parameter(np, CGAL::internal_np::callback), otherwise);
}

} // namespace internal

/// The points of any range as ffit's scan: each item's point through `point_map` (and its normal
/// through `normal_map`, where one is given), converted to doubles once.
/// \throw InvalidInput for a normal map that gives a non-finite normal or a point that is not
///   finite (`check_geometry`'s messages, naming "the point range").
template <class PointRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Geometry from_points(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values()) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  const auto point_map = Helper::get_const_point_map(points, np);
  Geometry g;
  for (const auto& item : points) g.points.push_back(to_point(internal::as_vec3(get(point_map, item))));
  if constexpr (Helper::has_normal_map()) {
    const auto normal_map = Helper::get_normal_map(points, np);
    for (const auto& item : points) g.normals.push_back(to_vector(internal::as_vec3(get(normal_map, item))));
  }
  check_geometry(g, "the point range");
  return g;
}

/// A `Point_set_3`'s points, and its normals where it has them (its own maps).
template <class Point, class Vector>
Geometry from_points(const CGAL::Point_set_3<Point, Vector>& points) {
  if (points.has_normal_map()) return from_points(points, CGAL::parameters::point_map(points.point_map()).normal_map(points.normal_map()));
  return from_points(points, CGAL::parameters::point_map(points.point_map()));
}

/// Any FaceGraph of triangles (a `Surface_mesh`, a `Polyhedron_3`, ...) as ffit's soup: its
/// vertices through `vertex_point_map` (default: the graph's own), in the order of `vertices(g)`,
/// its faces' corners in their order (the mesh's orientation kept), each vertex's normal from its
/// faces. \throw InvalidInput for a face that is not a triangle (none is dropped:
/// `CGAL::Polygon_mesh_processing::triangulate_faces` makes them), or a vertex that is not finite.
template <class FaceGraph, class NamedParameters = CGAL::parameters::Default_named_parameters>
Geometry from_mesh(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values()) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  using vertex_descriptor = typename boost::graph_traits<FaceGraph>::vertex_descriptor;
  const auto vpm = choose_parameter(get_parameter(np, CGAL::internal_np::vertex_point), get_const_property_map(CGAL::vertex_point, graph));
  Geometry g;
  std::unordered_map<vertex_descriptor, std::uint32_t> index;
  for (vertex_descriptor v : vertices(graph)) {
    index.emplace(v, static_cast<std::uint32_t>(g.points.size()));
    g.points.push_back(to_point(internal::as_vec3(get(vpm, v))));
  }
  std::size_t k = 0;
  for (const auto f : faces(graph)) {
    Face face{};
    std::size_t corners = 0;
    for (const vertex_descriptor v : vertices_around_face(halfedge(f, graph), graph)) {
      if (corners < 3) face[corners] = index.at(v);
      ++corners;
    }
    if (corners != 3)
      throw InvalidInput("the mesh", "face " + std::to_string(k) + " has " + std::to_string(corners) +
                                         " vertices: ffit takes triangles (CGAL::Polygon_mesh_processing::triangulate_faces makes them)");
    g.faces.push_back(face);
    ++k;
  }
  check_geometry(g, "the mesh");
  g.normals = vertex_normals(g.points, g.faces);
  return g;
}

/// `ffit::prepare_region` on a range of points (`from_points`); its `callback` named parameter
/// is the set-up's (`CallControl`).
template <class PointRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Region prepare_region(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values(), Engine engine = Engine::cgal) {
  CallControl control;
  control.callback = internal::callback_of(np, {});
  return ffit::prepare_region(from_points(points, np), "the point range", engine, nullptr, control);
}

/// The same for a `Point_set_3` with its own maps.
template <class Point, class Vector>
Region prepare_region(const CGAL::Point_set_3<Point, Vector>& points, Engine engine = Engine::cgal) {
  return ffit::prepare_region(from_points(points), "the point set", engine);
}

/// The region of a surface (`from_mesh`): its faces sampled by area where its vertices are sparse,
/// and its distances measured to the surface itself (as `ffit recognize` does with a mesh file).
template <class FaceGraph, class NamedParameters = CGAL::parameters::Default_named_parameters>
Region prepare_surface_region(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values(),
                              Engine engine = Engine::cgal) {
  const Geometry whole = from_mesh(graph, np);
  Geometry surface;
  const Geometry samples = region_of(whole, Roi{}, "the mesh", 20000, nullptr, &surface);
  CallControl control;
  control.callback = internal::callback_of(np, {});
  return ffit::prepare_region(samples, "the mesh", engine, &surface, control);
}

/// Recognizes the feature a range of points holds (`ffit::recognize`); the named parameters'
/// `callback`, where given, is the call's (over `options.fit.control.callback`).
template <class PointRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
Recognition recognize(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values(), RecognizeOptions options = {}) {
  options.fit.control.callback = internal::callback_of(np, options.fit.control.callback);
  return ffit::recognize(prepare_region(points, np, options.fit.engine), options);
}

/// The same for a `Point_set_3` with its own maps.
template <class Point, class Vector>
Recognition recognize(const CGAL::Point_set_3<Point, Vector>& points, RecognizeOptions options = {}) {
  return ffit::recognize(prepare_region(points, options.fit.engine), options);
}

/// Recognizes the feature a surface holds (`prepare_surface_region`, `ffit::recognize`).
template <class FaceGraph, class NamedParameters = CGAL::parameters::Default_named_parameters>
Recognition recognize_surface(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values(), RecognizeOptions options = {}) {
  options.fit.control.callback = internal::callback_of(np, options.fit.control.callback);
  return ffit::recognize(prepare_surface_region(graph, np, options.fit.engine), options);
}

/// Fits one type to a range of points (`ffit::fit_template`).
template <class PointRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
FitResult fit(const PointRange& points, TemplateType type, const NamedParameters& np = CGAL::parameters::default_values(), FitOptions options = {}) {
  options.control.callback = internal::callback_of(np, options.control.callback);
  return ffit::fit_template(prepare_region(points, np, options.engine), type, options);
}

/// Tracks a tube through a range of points from `start` (any kernel's point on or inside it:
/// `ffit::track_tube`); `callback` as above.
template <class PointRange, class Point3, class NamedParameters = CGAL::parameters::Default_named_parameters>
Track track_tube(const PointRange& points, const Point3& start, const NamedParameters& np = CGAL::parameters::default_values(),
                 TrackOptions options = {}) {
  options.control.callback = internal::callback_of(np, options.control.callback);
  return ffit::track_tube(PointSetDistance(from_points(points, np).points), internal::as_vec3(start), options, "the point range");
}

namespace internal {

/// Moves the points that `items` are the keys of through `map` (read, deformed, written back) by
/// edits of a template fitted to them (for this header's own use).
template <class Items, class Map>
void deform_through(Items&& items, Map map, const FeatureTemplate& fitted, const std::vector<Edit>& edits, const DeformOptions& options) {
  using Point3 = typename boost::property_traits<Map>::value_type;
  std::vector<Vec3> at;
  for (auto&& item : items) at.push_back(as_vec3(get(map, item)));
  const std::vector<Vec3> moved = ffit::deform(at, fitted, edits, options);
  std::size_t k = 0;
  for (auto&& item : items) {
    const Vec3& p = moved[k++];
    put(map, item, Point3(p.x(), p.y(), p.z()));
  }
}

} // namespace internal

/// Moves a FaceGraph's vertices in place by edits of a template fitted to it (`ffit::deform`),
/// through its `vertex_point_map` (the kernel's points written back).
template <class FaceGraph, class NamedParameters = CGAL::parameters::Default_named_parameters>
void deform_in_place(FaceGraph& graph, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                     const NamedParameters& np = CGAL::parameters::default_values(), const DeformOptions& options = {}) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  internal::deform_through(vertices(graph),
                           choose_parameter(get_parameter(np, CGAL::internal_np::vertex_point), get_property_map(CGAL::vertex_point, graph)),
                           fitted, edits, options);
}

/// Moves a range's points in place by edits of a template fitted to them (`ffit::deform`), through
/// its `point_map` (which must be writable: a `Point_set_3`'s own, or the identity on a vector of
/// points).
template <class PointRange, class NamedParameters = CGAL::parameters::Default_named_parameters>
void deform_points_in_place(PointRange& points, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                            const NamedParameters& np = CGAL::parameters::default_values(), const DeformOptions& options = {}) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  internal::deform_through(points, Helper::get_point_map(points, np), fitted, edits, options);
}

/// A point of ffit's as the kernel's.
template <class K>
typename K::Point_3 to_point_3(const Vec3& p) {
  return typename K::Point_3(p.x(), p.y(), p.z());
}

/// A vector of ffit's as the kernel's.
template <class K>
typename K::Vector_3 to_vector_3(const Vec3& v) {
  return typename K::Vector_3(v.x(), v.y(), v.z());
}

/// A template's center (`Pose::center`) as the kernel's point.
template <class K>
typename K::Point_3 center(const FeatureTemplate& t) {
  return to_point_3<K>(t.pose().center);
}

/// The plane a template stands on at its center: through its center, across its normal (a
/// bump's, ridge's, hole's or step's base plane; a tube's section plane's normal is its axis,
/// see `axis_line`).
template <class K>
typename K::Plane_3 base_plane(const FeatureTemplate& t) {
  return typename K::Plane_3(center<K>(t), to_vector_3<K>(t.pose().normal()));
}

/// The line through a template's center along its axis (a ridge's or step's direction, a tube's
/// axis, a bump's or hole's long semi-axis).
template <class K>
typename K::Line_3 axis_line(const FeatureTemplate& t) {
  return typename K::Line_3(center<K>(t), to_vector_3<K>(t.pose().axis()));
}

/// One of ffit's meshes (a digitized `T^I` or `T^O`, a swept surface) as a `Surface_mesh` of the
/// kernel's points.
template <class K>
CGAL::Surface_mesh<typename K::Point_3> to_surface_mesh(const Mesh& mesh) {
  CGAL::Surface_mesh<typename K::Point_3> out;
  std::vector<typename CGAL::Surface_mesh<typename K::Point_3>::Vertex_index> index(mesh.num_vertices());
  for (const Mesh::Vertex_index v : mesh.vertices()) index[v.idx()] = out.add_vertex(to_point_3<K>(to_eigen(mesh.point(v))));
  for (const Mesh::Face_index f : mesh.faces()) {
    std::vector<typename CGAL::Surface_mesh<typename K::Point_3>::Vertex_index> corners;
    for (const Mesh::Vertex_index v : vertices_around_face(mesh.halfedge(f), mesh)) corners.push_back(index[v.idx()]);
    out.add_face(corners);
  }
  return out;
}

/// A template's `T^I` (the surface it claims on the scan) digitized at `density` as a
/// `Surface_mesh` of the kernel's points.
template <class K>
CGAL::Surface_mesh<typename K::Point_3> inner_surface(const FeatureTemplate& t, int density = 60) {
  return to_surface_mesh<K>(t.digitize(density).inner);
}

/// A template's `T^O` (a hole's disk over its void; empty for a type without one) likewise.
template <class K>
CGAL::Surface_mesh<typename K::Point_3> outer_surface(const FeatureTemplate& t, int density = 60) {
  return to_surface_mesh<K>(t.digitize(density).outer);
}

/// A track's path (its steps' centers, in order) as the kernel's points.
template <class K>
std::vector<typename K::Point_3> path(const Track& track) {
  std::vector<typename K::Point_3> out;
  for (const TrackStep& s : track.steps) out.push_back(to_point_3<K>(s.center));
  return out;
}

} // namespace ffit::cgal
