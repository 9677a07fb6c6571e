// Edit a mesh in place through the template fitted to it: a ridge (height 0.6, half-width 1.2)
// across a 10 x 10 Surface_mesh of Epick points, recognized, then lowered to half its height
// by moving the mesh's own vertices (ffit::cgal::deform_in_place); the mesh is recognized again
// to show the edit: a ridge of height 0.3.
//   deform_in_place [edited.off]
#include <cmath>
#include <cstdio>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/boost/graph/IO/polygon_mesh_io.h>

#include <ffit/cgal.h>
#include <ffit/templates/ridge.h>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<K::Point_3>;

namespace {

// The recognized ridge's height (0 when no ridge is recognized).
double ridge_height(const SurfaceMesh& mesh, std::unique_ptr<ffit::FeatureTemplate>* fitted = nullptr) {
  ffit::Recognition r = ffit::cgal::recognize_surface(mesh);
  for (ffit::FitResult& c : r.candidates)
    if (c.type == r.type && r.type == ffit::TemplateType::ridge) {
      const ffit::FeatureParameters parameters = c.parameters();
      if (fitted) *fitted = std::move(c.fitted);
      return ffit::get<ffit::RidgeParams>(parameters).height;
    }
  return 0;
}

} // namespace

int main(int argc, char** argv) {
  ffit::RidgeParams truth;
  truth.height = 0.6, truth.half_width = 1.2;
  ffit::Patch patch;
  patch.length_x = patch.length_y = 10;
  SurfaceMesh mesh = ffit::cgal::inner_surface<K>(ffit::RidgeTemplate(truth, patch), 80);

  std::unique_ptr<ffit::FeatureTemplate> ridge;
  const double before = ridge_height(mesh, &ridge);
  if (!ridge) return std::fprintf(stderr, "no ridge recognized\n"), 1;
  ffit::cgal::deform_in_place(mesh, *ridge, {ffit::Edit::scale("height", 0.5)});
  const double after = ridge_height(mesh);
  std::printf("ridge height %.4f, after the edit %.4f\n", before, after);
  if (argc > 1) CGAL::IO::write_polygon_mesh(argv[1], mesh);
  return std::abs(before / truth.height - 1) < 0.02 && std::abs(after / (0.5 * truth.height) - 1) < 0.03 ? 0 : 1;
}
