// Choosing a distance engine.
#include "ffit/distance/engine.h"

#include "ffit/distance/distance.h"
#include "ffit/distance/embree.h"
#include "ffit/kernel/error.h"

namespace ffit {

std::string to_string(Engine engine) { return engine == Engine::embree ? "embree" : "cgal"; }

Engine engine_from_string(const std::string& name) {
  if (name == "cgal") return Engine::cgal;
  if (name == "embree") return Engine::embree;
  throw InvalidArgument("unknown engine '" + name + "' (expected cgal or embree)");
}

bool engine_available(Engine engine) { return engine == Engine::cgal || EmbreeMeshDistance::available(); }

void require_engine(Engine engine) {
  if (!engine_available(engine))
    throw InvalidArgument("the distance engine '" + to_string(engine) +
                          "' is not built into this ffit (configure with -DFFIT_WITH_EMBREE=ON, needs libembree-dev)");
}

std::unique_ptr<DistanceField> point_distance(std::vector<Point> points, Engine engine) {
  require_engine(engine);
  if (engine == Engine::embree) return std::make_unique<EmbreePointSetDistance>(points);
  return std::make_unique<PointSetDistance>(std::move(points));
}

std::unique_ptr<DistanceField> mesh_distance(const Geometry& geometry, Engine engine) {
  require_engine(engine);
  if (engine == Engine::embree) return std::make_unique<EmbreeMeshDistance>(geometry);
  return std::make_unique<MeshDistance>(geometry);
}

std::unique_ptr<DistanceField> make_distance_field(const Geometry& geometry, Engine engine) {
  if (geometry.is_mesh() && has_area(geometry)) return mesh_distance(geometry, engine);
  return point_distance(geometry.points, engine);
}

} // namespace ffit
