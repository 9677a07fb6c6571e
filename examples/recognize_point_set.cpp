// Recognize the feature a Point_set_3 with normals holds, and fit one type on it: CGAL's
// cube.pwn (50,000 points with normals off a machined block), the points in a box across one of
// its edges. The answer is a step 0.0513 high at y = 0.2563 (README's main job).
//   recognize_point_set data/cgal/cube.pwn
#include <cmath>
#include <cstdio>
#include <string>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Point_set_3.h>
#include <CGAL/Point_set_3/IO/XYZ.h>

#include <ffit/cgal.h>
#include <ffit/templates/step.h>

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

int main(int argc, char** argv) {
  if (argc != 2) return std::fprintf(stderr, "usage: recognize_point_set cube.pwn\n"), 2;
  CGAL::Point_set_3<K::Point_3> all;
  all.add_normal_map();
  if (!CGAL::IO::read_XYZ(std::string(argv[1]), all))
    return std::fprintf(stderr, "%s: not a readable .pwn file\n", argv[1]), 2;
  // the box of the README's main job
  const K::Iso_cuboid_3 box(K::Point_3(-0.12, 0.21, 0.25), K::Point_3(0.12, 0.31, 0.45));
  CGAL::Point_set_3<K::Point_3> region;
  region.add_normal_map();
  for (const auto& i : all)
    if (!box.has_on_unbounded_side(all.point(i))) region.insert(all.point(i), all.normal(i));

  ffit::RecognizeOptions options;
  options.fit.control.callback = [](double done) {
    std::fprintf(stderr, "\r%3.0f%%", 100 * done);
    return true;
  };
  const ffit::Recognition r = ffit::cgal::recognize(region, options); // (its point and normal maps found by themselves)
  std::fprintf(stderr, "\n");
  std::printf("recognized: %s (%.1f ahead of the runner-up in BIC)\n", ffit::to_string(r.type).c_str(),
              r.margin.runner_up);
  // one type fitted alone on the same points, its maps given as named parameters
  const ffit::FitResult alone =
      ffit::cgal::fit(region, ffit::TemplateType::step,
                      CGAL::parameters::point_map(region.point_map()).normal_map(region.normal_map()));
  std::printf("the step fitted alone: %s, sigma %.2g\n", alone.found ? "found" : "not found", alone.sigma);
  for (const ffit::FitResult& c : r.candidates) {
    if (c.type != r.type) continue;
    const ffit::FeatureParameters parameters = c.parameters(); // typed, no cast
    const auto* step = ffit::get_if<ffit::StepParams>(&parameters);
    const K::Line_3 edge = ffit::cgal::axis_line<K>(*c.fitted);
    std::printf("height %.4f +- %.2g, edge through (%.4f, %.4f, %.4f) along (%.3f, %.3f, %.3f)\n", step->height,
                c.standard_errors.intrinsic[0], edge.point().x(), edge.point().y(), edge.point().z(),
                edge.to_vector().x(), edge.to_vector().y(), edge.to_vector().z());
    return r.type == ffit::TemplateType::step && alone.found && std::abs(std::abs(step->height) - 0.0513) < 0.001 &&
                   std::abs(edge.point().y() - 0.2563) < 0.002
               ? 0
               : 1;
  }
  return 1;
}
