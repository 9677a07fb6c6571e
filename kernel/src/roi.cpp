#include "ffit/kernel/roi.h"

#include <cmath>
#include <cstdlib>
#include <sstream>

#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/numeric.h"

namespace ffit {
namespace {

std::vector<double> parse_numbers(const std::string& roi, const std::string& list) {
  std::vector<double> values;
  std::size_t at = 0;
  for (;;) { // every item, the empty one after a trailing comma too
    const std::size_t comma = list.find(',', at);
    const std::string item = list.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    double value = 0;
    if (!parse_decimal(item, value))
      throw InvalidArgument("--roi '" + roi + "': " + (item.empty() ? std::string("an empty number (a comma too many?)") : "'" + item + "' is not a finite number"));
    values.push_back(value);
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  return values;
}

} // namespace

bool Roi::contains(const Vec3& p) const {
  switch (kind) {
  case Kind::all: return true;
  case Kind::sphere: return safe_distance(p, center) <= radius; // no square to overflow at 1e300
  case Kind::box: return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  return false;
}

Roi Roi::parse(const std::string& text) {
  const std::size_t colon = text.find(':');
  const std::string kind = text.substr(0, colon);
  if (colon == std::string::npos || (kind != "sphere" && kind != "box"))
    throw InvalidArgument("--roi '" + text + "': expected sphere:X,Y,Z,R or box:XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
  const std::vector<double> v = parse_numbers(text, text.substr(colon + 1));
  Roi roi;
  if (kind == "sphere") {
    if (v.size() != 4) throw InvalidArgument("--roi '" + text + "': a sphere takes 4 numbers X,Y,Z,R");
    if (v[3] <= 0) throw InvalidArgument("--roi '" + text + "': the radius must be positive");
    roi.kind = Kind::sphere;
    roi.center = Vec3(v[0], v[1], v[2]);
    roi.radius = v[3];
  } else {
    if (v.size() != 6) throw InvalidArgument("--roi '" + text + "': a box takes 6 numbers XMIN,YMIN,ZMIN,XMAX,YMAX,ZMAX");
    roi.kind = Kind::box;
    roi.min = Vec3(v[0], v[1], v[2]);
    roi.max = Vec3(v[3], v[4], v[5]);
    if ((roi.min.array() > roi.max.array()).any())
      throw InvalidArgument("--roi '" + text + "': a minimum exceeds its maximum");
  }
  return roi;
}

Geometry select_region(const Geometry& geometry, const Roi& roi, const std::string& source,
                       std::vector<std::size_t>* indices) {
  constexpr std::uint32_t unselected = 0xffffffffu;
  std::vector<std::uint32_t> remap(geometry.points.size(), unselected);
  Geometry region;
  if (indices) indices->clear();
  for (std::size_t i = 0; i < geometry.points.size(); ++i) {
    if (!roi.contains(to_eigen(geometry.points[i]))) continue;
    remap[i] = static_cast<std::uint32_t>(region.points.size());
    region.points.push_back(geometry.points[i]);
    if (geometry.has_normals()) region.normals.push_back(geometry.normals[i]);
    if (indices) indices->push_back(i);
  }
  if (region.points.size() < min_region_points)
    throw InvalidInput(source, (roi.kind == Roi::Kind::all ? "the region holds " : "the region of interest selects ") +
                                   std::to_string(region.points.size()) + (region.points.size() == 1 ? " point" : " points") + "; at least " +
                                   std::to_string(min_region_points) + " are needed");
  for (const Face& f : geometry.faces) {
    const Face g{remap[f[0]], remap[f[1]], remap[f[2]]};
    if (g[0] != unselected && g[1] != unselected && g[2] != unselected) region.faces.push_back(g);
  }
  return region;
}

} // namespace ffit
