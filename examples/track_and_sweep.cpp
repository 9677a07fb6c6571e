// Track a tube through a point range and sweep it into a surface: a helix tube (radius 1, helix
// radius 5, pitch 6, one turn) sampled as a std::vector of the kernel's points with a noise of
// 1% of the radius, tracked from a point on its wall; the track's path and mean radius are
// printed, the swept surface written as a mesh.
//   track_and_sweep [swept.off]
#include <cmath>
#include <cstdio>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <ffit/cgal.h>
#include <ffit/extend/sweep.h>
#include <ffit/templates/shapes.h>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

int main(int argc, char** argv) {
  const std::vector<ffit::Vec3> axis = ffit::helix_centerline(5, 6, 1, 400);
  ffit::ScanOptions scan;
  scan.points = 15000, scan.noise = 0.01, scan.seed = 3, scan.with_normals = false;
  const ffit::Geometry wall =
      ffit::sample_surface(ffit::sweep_circle(axis, std::vector<double>(axis.size(), 1.0), false, 32), scan);
  std::vector<K::Point_3> points;
  for (const ffit::Point& p : wall.points) points.emplace_back(p.x(), p.y(), p.z());

  const ffit::Vec3 on_wall = axis[200] + ffit::any_perpendicular((axis[201] - axis[199]).normalized());
  const K::Point_3 start(on_wall.x(), on_wall.y(), on_wall.z());
  ffit::TrackOptions options;
  options.control.threads = 2; // (this call's own; the process's other TBB work keeps its limit)
  // (its options, then CGAL's named parameters last, as in Polygon Mesh Processing; the callback
  // sees one sweep from 0 to 1, the points' search tree included)
  const ffit::Track track = ffit::cgal::track_tube(points, start, options, CGAL::parameters::callback([](double done) {
                                                     std::fprintf(stderr, "\r%3.0f%%", 100 * done);
                                                     return true;
                                                   }));
  std::fprintf(stderr, "\n");
  double radius = 0;
  for (const ffit::TrackStep& s : track.steps) radius += s.value("radius") / static_cast<double>(track.steps.size());
  const std::vector<K::Point_3> path = ffit::cgal::path<K>(track);
  std::printf(
      "%zu steps from (%.2f, %.2f, %.2f) to (%.2f, %.2f, %.2f), %.1f long, mean radius %.4f; stopped: %s / %s\n",
      track.steps.size(), path.front().x(), path.front().y(), path.front().z(), path.back().x(), path.back().y(),
      path.back().z(), track.length, radius, ffit::to_string(track.stopped_because).c_str(),
      ffit::to_string(track.stopped_back).c_str());
  CGAL::Surface_mesh<K::Point_3> swept;
  ffit::cgal::swept_surface(track, swept); // (into any FaceGraph of any kernel)
  if (argc > 1) CGAL::IO::write_polygon_mesh(argv[1], swept);
  std::printf("swept surface: %zu faces\n", static_cast<std::size_t>(swept.number_of_faces()));
  const double helix_length = std::hypot(2 * M_PI * 5, 6.0); // (one turn)
  return std::abs(radius - 1) < 0.02 && track.length > 0.8 * helix_length && swept.number_of_faces() > 0 ? 0 : 1;
}
