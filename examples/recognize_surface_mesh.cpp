// Recognize the feature a Surface_mesh holds, on a kernel other than ffit's own: a bump
// (height 0.8, radii 2.5 x 1.5) on a 10 x 10 patch, meshed as CGAL::Simple_cartesian<double>
// points, its vertices jittered by a seeded noise of 1% of the height. The answer: a bump with
// those numbers, its base plane z = 0.
//   recognize_surface_mesh [out.off]   (writes the fitted T^I there)
#include <cmath>
#include <cstdio>
#include <random>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <ffit/cgal.h>
#include <ffit/templates/bump.h>

using K = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<K::Point_3>;

int main(int argc, char** argv) {
  // the "scan": a bump digitized by ffit itself, as the application's mesh type, jittered
  ffit::BumpParams truth;
  truth.height = 0.8, truth.radius_u = 2.5, truth.radius_v = 1.5;
  ffit::Patch patch;
  patch.length_x = patch.length_y = 10;
  SurfaceMesh mesh = ffit::cgal::inner_surface<K>(ffit::BumpTemplate(truth, patch), 90);
  std::mt19937 random(7);
  std::normal_distribution<double> jitter(0, 0.01 * truth.height);
  for (const auto v : mesh.vertices()) mesh.point(v) = mesh.point(v) + K::Vector_3(0, 0, jitter(random));

  const ffit::Recognition r = ffit::cgal::recognize_surface(mesh); // (its vertex point map by default)
  std::printf("recognized: %s, %.1f ahead of none in BIC\n", ffit::to_string(r.type).c_str(), r.margin.none);
  for (const ffit::FitResult& c : r.candidates) {
    if (c.type != r.type) continue;
    const ffit::FeatureParameters parameters = c.parameters();
    const auto* bump = ffit::get_if<ffit::BumpParams>(&parameters);
    const K::Plane_3 base = ffit::cgal::base_plane<K>(*c.fitted);
    std::printf("height %.4f, radii %.4f x %.4f, base plane %.4f x + %.4f y + %.4f z + %.4f = 0\n", bump->height,
                bump->radius_u, bump->radius_v, base.a(), base.b(), base.c(), base.d());
    if (argc > 1) {
      SurfaceMesh fitted = ffit::cgal::inner_surface<K>(*c.fitted, 40);
      CGAL::IO::write_polygon_mesh(argv[1], fitted);
    }
    const bool right = std::abs(bump->height / truth.height - 1) < 0.02 &&
                       std::abs(bump->radius_u / truth.radius_u - 1) < 0.02 &&
                       std::abs(bump->radius_v / truth.radius_v - 1) < 0.02;
    return right ? 0 : 1;
  }
  return 1;
}
