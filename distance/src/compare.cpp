#include "ffit/distance/compare.h"

#include <algorithm>
#include <vector>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"

namespace ffit {
namespace {

// A mesh none of whose faces has an area is measured as the point set of its vertices.
Geometry measurable(Geometry g) {
  if (!has_area(g)) g.faces.clear();
  return g;
}

} // namespace

Comparison compare(const Geometry& A, const Geometry& B, const CompareOptions& o, const std::string& a_name,
                   const std::string& b_name) {
  if (!(o.hausdorff_spacing >= 0))
    throw InvalidArgument("CompareOptions::hausdorff_spacing must be 0 (automatic) or a positive length");
  if (o.hausdorff_samples < 1000) throw InvalidArgument("CompareOptions::hausdorff_samples must be 1000 or more");
  if (A.points.empty()) throw InvalidInput(a_name, "holds no points to measure");
  if (B.points.empty()) throw InvalidInput(b_name, "holds no points to measure");
  // a frame of both (the numbers scaled back); a glitch far off is named rather than measured
  std::vector<Point> both = A.points;
  both.insert(both.end(), B.points.begin(), B.points.end());
  Frame frame = robust_frame(both);
  if (!(frame.scale > 0)) frame.scale = 1; // every point identical: distances are 0 in any frame
  check_far_points(A.points, frame, a_name);
  check_far_points(B.points, frame, b_name);
  const Geometry a = measurable(in_frame(A, frame)), b = measurable(in_frame(B, frame));
  const auto field_a = make_distance_field(a, o.engine);
  const auto field_b = make_distance_field(b, o.engine);
  const double asked = o.hausdorff_spacing > 0 ? o.hausdorff_spacing / frame.scale : default_hausdorff_spacing(a, b);
  HausdorffSampling sa, sb;
  const double h = std::max(directed_hausdorff(a, *field_b, asked, &sa, o.hausdorff_samples),
                            directed_hausdorff(b, *field_a, asked, &sb, o.hausdorff_samples));
  const double s = frame.scale;
  Comparison c;
  c.mdhd_ab = mdhd(a, *field_b) * s;
  c.mdhd_ba = mdhd(b, *field_a) * s;
  c.hausdorff = h * s;
  c.sigma_ab = a.points.size() >= 2 ? sigma(point_distances(a.points, *field_b)) * s : 0.0;
  c.hausdorff_spacing = std::max(sa.spacing, sb.spacing) * s;
  c.hausdorff_spacing_requested = asked * s;
  c.hausdorff_samples = sa.samples + sb.samples;
  return c;
}

} // namespace ffit
