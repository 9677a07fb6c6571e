/// \file
/// The distance engines, chosen per run: CGAL's (a kd-tree for point sets, the AABB tree for
/// meshes; always built) or Embree's (`FFIT_WITH_EMBREE`). Everything that measures distances
/// takes a `DistanceField` made here, so the same fit runs on either.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ffit/kernel/distance_field.h"
#include "ffit/kernel/types.h"

namespace ffit {

/// A distance engine.
enum class Engine {
  cgal,  ///< CGAL's kd-tree and AABB tree (the default)
  embree ///< Embree's BVH and `rtcPointQuery`, distances in double precision
};
/// "cgal" or "embree".
std::string to_string(Engine engine);
/// \throw InvalidArgument for any other name.
Engine engine_from_string(const std::string& name);
/// Whether this build of ffit has the engine.
bool engine_available(Engine engine);
/// \throw InvalidArgument, saying how to build it, when this build of ffit lacks the engine.
void require_engine(Engine engine);

/// The distance to a point set on an engine. \pre `points` is not empty.
/// \throw InvalidArgument when the engine is not built.
std::unique_ptr<DistanceField> point_distance(std::vector<Point> points, Engine engine = Engine::cgal);
/// The distance to a mesh's non-degenerate triangles on an engine.
/// \throw InvalidArgument when it has none, or the engine is not built.
std::unique_ptr<DistanceField> mesh_distance(const Geometry& geometry, Engine engine = Engine::cgal);

/// The distance field of a geometry on an engine: its mesh if it has non-degenerate faces, else
/// its points (`make_distance_field` of distance.h, on the engine).
std::unique_ptr<DistanceField> make_distance_field(const Geometry& geometry, Engine engine);

} // namespace ffit
