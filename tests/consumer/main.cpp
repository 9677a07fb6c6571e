// Digitizes a bump, samples a scan from it and measures M(T^I, R): the library as an
// application would use it.
#include <cstdio>

#include <ffit/distance/distance.h>
#include <ffit/templates/bump.h>
#include <ffit/templates/shapes.h>
#include <ffit/templates/templates.h>
#include <ffit/version.h>

int main() {
  ffit::BumpParams params;
  params.pose = ffit::Pose::from_axes(ffit::Vec3::Zero(), ffit::Vec3::UnitZ(), ffit::Vec3::UnitX());
  params.height = 1, params.radius_u = 2, params.radius_v = 1;
  ffit::Patch patch;
  patch.length_x = patch.length_y = 8;
  const ffit::BumpTemplate bump(params, patch);
  ffit::ScanOptions options;
  options.points = 20000;
  const ffit::Geometry scan = ffit::sample_template(bump, options);
  const ffit::Mesh inner = bump.digitize(30).inner;
  const double m = ffit::mdhd(inner, ffit::PointSetDistance(scan.points));
  std::printf("ffit %s: M(T^I, R) = %.4f over %zu template vertices\n", ffit::version(), m,
              static_cast<std::size_t>(inner.number_of_vertices()));
  return m < 0.1 ? 0 : 1;
}
