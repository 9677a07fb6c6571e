/// \file
/// ffit in CGAL's conventions: entry points that take any range of points with its property maps
/// and CGAL's named parameters (`CGAL::parameters::point_map(...).normal_map(...)`, a
/// `Point_set_3`'s own maps, with or without normals, `callback(...)`), any FaceGraph with its
/// vertex point map, on any Cartesian kernel (converted to ffit's doubles once, at the boundary),
/// and results back as the kernel's `Point_3`, `Vector_3`, `Plane_3`, `Line_3`, any FaceGraph,
/// output iterators of indices and property maps of distances.
///
/// As in CGAL's Polygon Mesh Processing, the named parameters come last. They read: `point_map`
/// and `normal_map` (a range; default: the identity and none, a `Point_set_3`'s own maps, its
/// normals where it has them), `vertex_point_map` (a graph; default: its internal one), `callback`
/// (a call's progress and stop, `CallControl::callback`: it overrides the options' own, and sees
/// one sweep from 0 to 1 for the whole call, the region's set-up included). The algorithms'
/// options stay ffit's structs (`RecognizeOptions`, `FitOptions`, `TrackOptions`,
/// `DeformOptions`, `SweepOptions`), given before the named parameters or left out.
///
///     CGAL::Point_set_3<K::Point_3> points = ...;                 // with normals, or without
///     const ffit::Recognition r = ffit::cgal::recognize(points);  // its maps found by themselves
///     const K::Plane_3 base = ffit::cgal::base_plane<K>(*r.candidates[0].fitted);
///     std::vector<std::size_t> on_it;
///     ffit::cgal::explained_points(points, r.candidates[0], std::back_inserter(on_it));
///
/// Every call throws what the library call behind it throws: `InvalidInput` for points that are
/// not finite (naming "the point range", "the point set" or "the mesh"), `InvalidArgument` for
/// options out of range or a map that holds nothing, `Interrupted` when the callback (or a stop
/// request) stops it (error.h, stop.h).
///
/// Header only: the templates are instantiated in the application's own sources, with its kernel.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <iterator>
#include <string>
#include <type_traits>
#include <unordered_map>
#include <vector>

#include <CGAL/Named_function_parameters.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/Euler_operations.h>
#include <CGAL/boost/graph/copy_face_graph.h>
#include <CGAL/boost/graph/helpers.h>
#include <CGAL/boost/graph/named_params_helper.h>
#include <CGAL/number_utils.h>

#include "ffit/extend/deform.h"
#include "ffit/extend/detect.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/parameters.h"

namespace ffit::cgal {

namespace internal {

/// A point or vector of any Cartesian kernel as ffit's doubles (for this header's own use).
template <class P>
Vec3 as_vec3(const P& p) {
  return Vec3(CGAL::to_double(p.x()), CGAL::to_double(p.y()), CGAL::to_double(p.z()));
}

/// Whether a type is a `Point_set_3` (for this header's own use).
template <class T>
struct is_point_set_3 : std::false_type {};
template <class P, class V>
struct is_point_set_3<CGAL::Point_set_3<P, V>> : std::true_type {};

/// Whether a type is a list of CGAL's named parameters (for this header's own use: the overloads
/// without options take only these).
template <class T>
struct is_named_parameters : std::false_type {};
template <class T, class Tag, class Base>
struct is_named_parameters<CGAL::Named_function_parameters<T, Tag, Base>> : std::true_type {};
/// Enables an overload only for a list of named parameters (for this header's own use).
template <class T>
using if_named_parameters = std::enable_if_t<is_named_parameters<std::decay_t<T>>::value, int>;

/// The empty list of named parameters (for this header's own use).
using Default = CGAL::parameters::Default_named_parameters;

/// What ffit's messages call a range (for this header's own use).
template <class PointRange>
const char* range_name() {
  return is_point_set_3<PointRange>::value ? "the point set" : "the point range";
}

/// Whether a property map can be read: a `Point_set_3`'s map of a property that was never added
/// cannot (it converts to false); any other map can (for this header's own use).
template <class Map>
bool readable(const Map& map) {
  if constexpr (std::is_constructible<bool, const Map&>::value)
    return static_cast<bool>(map);
  else
    return true;
}

/// The named parameters' callback, or `otherwise` where none is given (for this header's own use).
template <class NamedParameters>
std::function<bool(double)> callback_of(const NamedParameters& np, const std::function<bool(double)>& otherwise) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  return choose_parameter(get_parameter(np, CGAL::internal_np::callback), otherwise);
}

/// The call's control: the options' own, with the named parameters' callback over theirs (for
/// this header's own use).
template <class NamedParameters>
CallControl control_of(const NamedParameters& np, CallControl control) {
  control.callback = callback_of(np, control.callback);
  return control;
}

/// The share of a call's progress its region's set-up is (for this header's own use).
constexpr double setup_share = 0.1;

} // namespace internal

/// The points of any range as ffit's scan: each item's point through `point_map` (and its normal
/// through `normal_map`, where one is given or a `Point_set_3` has one), converted to doubles once.
/// \throw InvalidInput for a point or normal that is not finite (`check_geometry`'s messages,
///   naming "the point range" or "the point set").
/// \throw InvalidArgument for a map that holds nothing (a `Point_set_3`'s `normal_map()` given
///   before its `add_normal_map()`).
template <class PointRange, class NamedParameters = internal::Default>
Geometry from_points(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values()) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  const std::string name = internal::range_name<PointRange>();
  const auto point_map = Helper::get_const_point_map(points, np);
  if (!internal::readable(point_map)) throw InvalidArgument(name + ": its point map holds no points");
  Geometry g;
  for (const auto& item : points) g.points.push_back(to_point(internal::as_vec3(get(point_map, item))));
  if constexpr (Helper::has_normal_map()) {
    // (a Point_set_3's helper has a normal map whether its normals were added or not: without a
    // normal_map given, the set's own where it has one)
    bool normals = true;
    if constexpr (internal::is_point_set_3<PointRange>::value &&
                  CGAL::parameters::is_default_parameter<NamedParameters, CGAL::internal_np::normal_t>::value)
      normals = points.has_normal_map();
    if (normals) {
      const auto normal_map = Helper::get_normal_map(points, np);
      if (!internal::readable(normal_map))
        throw InvalidArgument(
            name + ": the normal map given holds no normals (a Point_set_3's normal_map() before add_normal_map()?)");
      for (const auto& item : points) g.normals.push_back(to_vector(internal::as_vec3(get(normal_map, item))));
    }
  }
  check_geometry(g, name);
  return g;
}

/// Any FaceGraph of triangles (a `Surface_mesh`, a `Polyhedron_3`, ...) as ffit's soup: its
/// vertices through `vertex_point_map` (default: the graph's own), in the order of `vertices(g)`,
/// its faces' corners in their order (the mesh's orientation kept), each vertex's normal from its
/// faces. \throw InvalidInput for a face that is not a triangle (none is dropped:
/// `CGAL::Polygon_mesh_processing::triangulate_faces` makes them), or a vertex that is not finite.
template <class FaceGraph, class NamedParameters = internal::Default>
Geometry from_mesh(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values()) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  using vertex_descriptor = typename boost::graph_traits<FaceGraph>::vertex_descriptor;
  const auto vpm = choose_parameter(get_parameter(np, CGAL::internal_np::vertex_point),
                                    get_const_property_map(CGAL::vertex_point, graph));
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
      throw InvalidInput(
          "the mesh",
          "face " + std::to_string(k) + " has " + std::to_string(corners) +
              " vertices: ffit takes triangles (CGAL::Polygon_mesh_processing::triangulate_faces makes them)");
    g.faces.push_back(face);
    ++k;
  }
  check_geometry(g, "the mesh");
  g.normals = vertex_normals(g.points, g.faces);
  return g;
}

/// `ffit::prepare_region` on a range of points (`from_points`), its distances on `engine`; the
/// `callback` named parameter is the set-up's (`CallControl`).
template <class PointRange, class NamedParameters = internal::Default>
Region prepare_region(const PointRange& points, Engine engine,
                      const NamedParameters& np = CGAL::parameters::default_values()) {
  CallControl control;
  control.callback = internal::callback_of(np, {});
  return ffit::prepare_region(from_points(points, np), internal::range_name<PointRange>(), engine, nullptr, control);
}

/// The same on CGAL's engine.
template <class PointRange, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Region prepare_region(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values()) {
  return prepare_region(points, Engine::cgal, np);
}

namespace internal {

/// A mesh's region (for this header's own use): its faces sampled by area where its vertices are
/// sparse, its distances to the surface itself.
template <class FaceGraph, class NamedParameters>
Region surface_region(const FaceGraph& graph, Engine engine, const NamedParameters& np) {
  const Geometry whole = from_mesh(graph, np);
  Geometry surface;
  const Geometry samples = region_of(whole, Roi{}, "the mesh", 20000, nullptr, &surface);
  return ffit::prepare_region(samples, "the mesh", engine, &surface);
}

} // namespace internal

/// The region of a surface (`from_mesh`): its faces sampled by area where its vertices are sparse,
/// and its distances measured to the surface itself (as `ffit recognize` does with a mesh file).
template <class FaceGraph, class NamedParameters = internal::Default>
Region prepare_surface_region(const FaceGraph& graph, Engine engine,
                              const NamedParameters& np = CGAL::parameters::default_values()) {
  Region out;
  run_controlled(internal::control_of(np, {}),
                 [&] { progress_span(0, 1, [&] { out = internal::surface_region(graph, engine, np); }); });
  return out;
}

/// The same on CGAL's engine.
template <class FaceGraph, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Region prepare_surface_region(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values()) {
  return prepare_surface_region(graph, Engine::cgal, np);
}

namespace internal {

/// Runs a region's set-up and a call on it as one controlled call (for this header's own use):
/// `control` (the options' own with the named parameters' callback) watches both, its callback
/// seeing one sweep from 0 to 1, the set-up its first `setup_share`.
template <class SetUp, class Work>
void set_up_and_run(const CallControl& control, SetUp&& set_up, Work&& work) {
  run_controlled(control, [&] {
    Region region;
    progress_span(0, setup_share, [&] { region = set_up(); });
    progress_span(setup_share, 1, [&] { work(region); });
  });
}

} // namespace internal

/// Recognizes the feature a range of points holds (its region set up, then `ffit::recognize`);
/// the named parameters' `callback`, where given, is the call's (over `options.fit.control`'s).
template <class PointRange, class NamedParameters = internal::Default>
Recognition recognize(const PointRange& points, RecognizeOptions options,
                      const NamedParameters& np = CGAL::parameters::default_values()) {
  const CallControl control = internal::control_of(np, options.fit.control);
  options.fit.control = {}; // (the call's: the inner calls are its parts)
  Recognition out;
  internal::set_up_and_run(
      control,
      [&] {
        return ffit::prepare_region(from_points(points, np), internal::range_name<PointRange>(), options.fit.engine);
      },
      [&](const Region& region) { out = ffit::recognize(region, options); });
  return out;
}

/// The same with the default options.
template <class PointRange, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Recognition recognize(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values()) {
  return recognize(points, RecognizeOptions{}, np);
}

/// Recognizes the feature a surface holds (`prepare_surface_region`, `ffit::recognize`).
template <class FaceGraph, class NamedParameters = internal::Default>
Recognition recognize_surface(const FaceGraph& graph, RecognizeOptions options,
                              const NamedParameters& np = CGAL::parameters::default_values()) {
  const CallControl control = internal::control_of(np, options.fit.control);
  options.fit.control = {};
  Recognition out;
  internal::set_up_and_run(
      control, [&] { return internal::surface_region(graph, options.fit.engine, np); },
      [&](const Region& region) { out = ffit::recognize(region, options); });
  return out;
}

/// The same with the default options.
template <class FaceGraph, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Recognition recognize_surface(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values()) {
  return recognize_surface(graph, RecognizeOptions{}, np);
}

/// Finds every feature of a range of points (`ffit::detect`); the named parameters' `callback`,
/// where given, is the call's (over `options.control`'s). `Detection::labels` is in the range's order.
template <class PointRange, class NamedParameters = internal::Default>
Detection detect(const PointRange& points, DetectOptions options,
                 const NamedParameters& np = CGAL::parameters::default_values()) {
  options.control = internal::control_of(np, options.control);
  return ffit::detect(from_points(points, np), internal::range_name<PointRange>(), options);
}

/// The same with the default options.
template <class PointRange, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Detection detect(const PointRange& points, const NamedParameters& np = CGAL::parameters::default_values()) {
  return detect(points, DetectOptions{}, np);
}

/// Finds every feature of a surface (its faces sampled by area, `ffit::detect`);
/// `Detection::labels` is per vertex of the graph, in the order of its vertices.
template <class FaceGraph, class NamedParameters = internal::Default>
Detection detect_surface(const FaceGraph& graph, DetectOptions options,
                         const NamedParameters& np = CGAL::parameters::default_values()) {
  options.control = internal::control_of(np, options.control);
  return ffit::detect(from_mesh(graph, np), "the mesh", options);
}

/// The same with the default options.
template <class FaceGraph, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Detection detect_surface(const FaceGraph& graph, const NamedParameters& np = CGAL::parameters::default_values()) {
  return detect_surface(graph, DetectOptions{}, np);
}

/// Fits one type to a range of points (its region set up, then `ffit::fit_template`).
template <class PointRange, class NamedParameters = internal::Default>
FitResult fit(const PointRange& points, TemplateType type, FitOptions options,
              const NamedParameters& np = CGAL::parameters::default_values()) {
  const CallControl control = internal::control_of(np, options.control);
  options.control = {};
  FitResult out;
  internal::set_up_and_run(
      control,
      [&] { return ffit::prepare_region(from_points(points, np), internal::range_name<PointRange>(), options.engine); },
      [&](const Region& region) { out = ffit::fit_template(region, type, options); });
  return out;
}

/// The same with the default options.
template <class PointRange, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
FitResult fit(const PointRange& points, TemplateType type,
              const NamedParameters& np = CGAL::parameters::default_values()) {
  return fit(points, type, FitOptions{}, np);
}

namespace internal {

/// A track of a range of points as one controlled call (for this header's own use): the points
/// read, then `track` (`ffit::track_tube` or `ffit::track_ridge` on points: in their working
/// frame, as the tool tracks) from `start`.
template <class PointRange, class Point3, class NamedParameters, class Tracker>
Track tracked(const PointRange& points, const Point3& start, TrackOptions options, const NamedParameters& np,
              Tracker&& track) {
  const CallControl control = control_of(np, options.control);
  options.control = {};
  Track out;
  run_controlled(control, [&] {
    Geometry data;
    progress_span(0, 0.01, [&] { data = from_points(points, np); });
    progress_span(0.01, 1, [&] { out = track(data.points, as_vec3(start), options, range_name<PointRange>()); });
  });
  return out;
}

} // namespace internal

/// Tracks a tube through a range of points from `start` (any kernel's point on or inside it:
/// `ffit::track_tube`); `callback` as above.
template <class PointRange, class Point3, class NamedParameters = internal::Default>
Track track_tube(const PointRange& points, const Point3& start, const TrackOptions& options,
                 const NamedParameters& np = CGAL::parameters::default_values()) {
  return internal::tracked(points, start, options, np, [](auto&&... a) { return ffit::track_tube(a...); });
}

/// The same with the default options.
template <class PointRange, class Point3, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Track track_tube(const PointRange& points, const Point3& start,
                 const NamedParameters& np = CGAL::parameters::default_values()) {
  return track_tube(points, start, TrackOptions{}, np);
}

/// Tracks a ridge (or a groove) of a range of points from `start` (on or near its crest:
/// `ffit::track_ridge`); `callback` as above.
template <class PointRange, class Point3, class NamedParameters = internal::Default>
Track track_ridge(const PointRange& points, const Point3& start, const TrackOptions& options,
                  const NamedParameters& np = CGAL::parameters::default_values()) {
  return internal::tracked(points, start, options, np, [](auto&&... a) { return ffit::track_ridge(a...); });
}

/// The same with the default options.
template <class PointRange, class Point3, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
Track track_ridge(const PointRange& points, const Point3& start,
                  const NamedParameters& np = CGAL::parameters::default_values()) {
  return track_ridge(points, start, TrackOptions{}, np);
}

namespace internal {

/// A range's points as vectors, read through its point map (for this header's own use).
template <class PointRange, class NamedParameters>
std::vector<Vec3> as_vec3s(const PointRange& points, const NamedParameters& np) {
  std::vector<Vec3> at;
  for (const Point& p : from_points(points, np).points) at.push_back(to_eigen(p));
  return at;
}

/// The positions of the set flags, written to `out` (for this header's own use).
template <class OutputIterator>
OutputIterator flagged_indices(const std::vector<char>& flags, OutputIterator out) {
  for (std::size_t i = 0; i < flags.size(); ++i)
    if (flags[i]) *out++ = i;
  return out;
}

} // namespace internal

/// Writes to `out` the position (in the range's order, from 0; a `Point_set_3`'s index where none
/// was removed) of every point of `points` that a fit explains (`ffit::explained_points`: within
/// three of its noise levels of its surface), as CGAL's Efficient RANSAC gives a shape's
/// `indices_of_assigned_points`. Returns the iterator past the last written.
template <class PointRange, class OutputIterator, class NamedParameters = internal::Default>
OutputIterator explained_points(const PointRange& points, const FitResult& fit, OutputIterator out,
                                const NamedParameters& np = CGAL::parameters::default_values()) {
  return internal::flagged_indices(ffit::explained_points(internal::as_vec3s(points, np), fit), out);
}

/// The same for the points on the feature itself (`FitResult::support`'s: a bump's footprint, a
/// ridge's or step's band, a hole's rim and wall) that the fit explains.
template <class PointRange, class OutputIterator, class NamedParameters = internal::Default>
OutputIterator support_points(const PointRange& points, const FitResult& fit, OutputIterator out,
                              const NamedParameters& np = CGAL::parameters::default_values()) {
  return internal::flagged_indices(ffit::explained_points(internal::as_vec3s(points, np), fit, true), out);
}

/// Puts each point's distance to a fitted template's `T^I` (exact, against its mesh digitized at
/// `density`: `ffit::distances_to_template`, the heat map of `ffit fit --distances`) into
/// `distance_map`, a writable property map from the range's items to a number.
template <class PointRange, class DistanceMap, class NamedParameters = internal::Default>
void distances_to_template(const PointRange& points, const FeatureTemplate& fitted, DistanceMap distance_map,
                           const NamedParameters& np = CGAL::parameters::default_values(), int density = 60) {
  const std::vector<double> d = ffit::distances_to_template(internal::as_vec3s(points, np), fitted, density);
  std::size_t k = 0;
  for (const auto& item : points) put(distance_map, item, d[k++]);
}

/// The same into a `Point_set_3`'s property `name` (a `double` property, added where it has none),
/// whose map is returned.
template <class Point, class Vector>
typename CGAL::Point_set_3<Point, Vector>::template Property_map<double> add_distance_map(
    CGAL::Point_set_3<Point, Vector>& points, const FeatureTemplate& fitted, const std::string& name = "distance",
    int density = 60) {
  auto map = points.template add_property_map<double>(name, 0.0).first;
  distances_to_template(points, fitted, map, CGAL::parameters::default_values(), density);
  return map;
}

namespace internal {

/// Moves the points that `items` are the keys of through `map` (read, deformed, written back) by
/// `deform(points)` (for this header's own use).
template <class Items, class Map, class Deform>
void deform_through(Items&& items, Map map, Deform&& deform) {
  using Point3 = typename boost::property_traits<Map>::value_type;
  std::vector<Vec3> at;
  for (auto&& item : items) at.push_back(as_vec3(get(map, item)));
  const std::vector<Vec3> moved = deform(at);
  std::size_t k = 0;
  for (auto&& item : items) {
    const Vec3& p = moved[k++];
    put(map, item, Point3(p.x(), p.y(), p.z()));
  }
}

/// A graph's vertex point map, writable: the named parameters' `vertex_point_map` or the graph's
/// own (for this header's own use).
template <class FaceGraph, class NamedParameters>
auto writable_vertex_points(FaceGraph& graph, const NamedParameters& np) {
  using CGAL::parameters::choose_parameter;
  using CGAL::parameters::get_parameter;
  return choose_parameter(get_parameter(np, CGAL::internal_np::vertex_point),
                          get_property_map(CGAL::vertex_point, graph));
}

} // namespace internal

/// Moves a FaceGraph's vertices in place by edits of a template fitted to it (`ffit::deform`),
/// through its `vertex_point_map` (the kernel's points written back).
template <class FaceGraph, class NamedParameters = internal::Default>
void deform_in_place(FaceGraph& graph, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                     const DeformOptions& options, const NamedParameters& np = CGAL::parameters::default_values()) {
  internal::deform_through(vertices(graph), internal::writable_vertex_points(graph, np),
                           [&](const std::vector<Vec3>& at) { return ffit::deform(at, fitted, edits, options); });
}

/// Moves a FaceGraph's vertices in place by edits of a track through it (a tube's or ridge's,
/// `ffit::deform`: a tube's points at a crossing go with the branch their faces' normals face).
template <class FaceGraph, class NamedParameters = internal::Default>
void deform_in_place(FaceGraph& graph, const Track& track, const std::vector<Edit>& edits, const DeformOptions& options,
                     const NamedParameters& np = CGAL::parameters::default_values()) {
  std::vector<Vec3> normals;
  for (const Vector& n : from_mesh(graph, np).normals) normals.push_back(to_eigen(n));
  internal::deform_through(
      vertices(graph), internal::writable_vertex_points(graph, np),
      [&](const std::vector<Vec3>& at) { return ffit::deform(at, track, edits, options, normals); });
}

/// `deform_in_place` with the default options (a fitted template's or a track's edits).
template <class FaceGraph, class Feature, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
void deform_in_place(FaceGraph& graph, const Feature& feature, const std::vector<Edit>& edits,
                     const NamedParameters& np = CGAL::parameters::default_values()) {
  deform_in_place(graph, feature, edits, DeformOptions{}, np);
}

/// Moves a range's points in place by edits of a template fitted to them (`ffit::deform`), through
/// its `point_map` (which must be writable: a `Point_set_3`'s own, or the identity on a vector of
/// points).
template <class PointRange, class NamedParameters = internal::Default>
void deform_points_in_place(PointRange& points, const FeatureTemplate& fitted, const std::vector<Edit>& edits,
                            const DeformOptions& options,
                            const NamedParameters& np = CGAL::parameters::default_values()) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  internal::deform_through(points, Helper::get_point_map(points, np),
                           [&](const std::vector<Vec3>& at) { return ffit::deform(at, fitted, edits, options); });
}

/// Moves a range's points in place by edits of a track through them (`ffit::deform`; a tube's
/// points at a crossing go with the branch their normals face, where the range has normals).
template <class PointRange, class NamedParameters = internal::Default>
void deform_points_in_place(PointRange& points, const Track& track, const std::vector<Edit>& edits,
                            const DeformOptions& options,
                            const NamedParameters& np = CGAL::parameters::default_values()) {
  using Helper = CGAL::Point_set_processing_3_np_helper<PointRange, NamedParameters>;
  std::vector<Vec3> normals;
  for (const Vector& n : from_points(points, np).normals) normals.push_back(to_eigen(n));
  internal::deform_through(points, Helper::get_point_map(points, np), [&](const std::vector<Vec3>& at) {
    return ffit::deform(at, track, edits, options, normals);
  });
}

/// `deform_points_in_place` with the default options (a fitted template's or a track's edits).
template <class PointRange, class Feature, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
void deform_points_in_place(PointRange& points, const Feature& feature, const std::vector<Edit>& edits,
                            const NamedParameters& np = CGAL::parameters::default_values()) {
  deform_points_in_place(points, feature, edits, DeformOptions{}, np);
}

/// Adds a track's swept surface (`ffit::swept_surface`: a tube's wall, a ridge's strip; every
/// branch of a tree) to any MutableFaceGraph of any kernel, its points through `vertex_point_map`
/// (default: the graph's own), converted by CGAL's `Cartesian_converter` (`copy_face_graph`).
/// \throw InvalidArgument for a track of fewer than 2 steps (3 when closed).
template <class FaceGraph, class NamedParameters = internal::Default>
void swept_surface(const Track& track, FaceGraph& out, const SweepOptions& options,
                   const NamedParameters& np = CGAL::parameters::default_values()) {
  CGAL::copy_face_graph(ffit::swept_surface(track, options), out, CGAL::parameters::default_values(), np);
}

/// The same with the default options.
template <class FaceGraph, class NamedParameters = internal::Default,
          internal::if_named_parameters<NamedParameters> = 0>
void swept_surface(const Track& track, FaceGraph& out, const NamedParameters& np = CGAL::parameters::default_values()) {
  swept_surface(track, out, SweepOptions{}, np);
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
  for (const Mesh::Vertex_index v : mesh.vertices())
    index[v.idx()] = out.add_vertex(to_point_3<K>(to_eigen(mesh.point(v))));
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

/// A track's path (its first branch's steps' centers, in order) as the kernel's points.
template <class K>
std::vector<typename K::Point_3> path(const Track& track) {
  std::vector<typename K::Point_3> out;
  for (const TrackStep& s : track.steps) out.push_back(to_point_3<K>(s.center));
  return out;
}

/// Every branch's path of a track (`Track::branches` in their order, each its steps' centers from
/// its junction outwards) as the kernel's points; one path for a track that does not branch.
template <class K>
std::vector<std::vector<typename K::Point_3>> branch_paths(const Track& track) {
  std::vector<std::vector<typename K::Point_3>> out;
  if (track.branches.empty()) return {path<K>(track)};
  for (const TrackBranch& b : track.branches) {
    out.emplace_back();
    for (const TrackStep& s : b.steps) out.back().push_back(to_point_3<K>(s.center));
  }
  return out;
}

} // namespace ffit::cgal
