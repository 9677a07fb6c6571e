// The distance back ends: CGAL's kd-tree for point sets, CGAL's AABB tree for triangle soups.
#include "ffit/distance/distance.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <unordered_map>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Fuzzy_sphere.h>
#include <CGAL/Orthogonal_k_neighbor_search.h>
#include <CGAL/Search_traits_3.h>
#include <CGAL/Search_traits_adapter.h>
#include <CGAL/Spatial_sort_traits_adapter_3.h>
#include <CGAL/property_map.h>
#include <CGAL/spatial_sort.h>
#include <boost/iterator/counting_iterator.hpp>

#include "ffit/kernel/error.h"
#include "ffit/kernel/large_buffer.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace {

// Beyond this magnitude the constructions of CGAL's trees (a point projected on a triangle takes
// products of three coordinates) overflow a double, and their exact fallback aborts (GMP cannot
// take an infinity): refused instead (work in a frame, frame.h). Below the smallest size a mesh
// may have, the same products underflow to 0 and 0/0.
constexpr double largest_coordinate = 1e100;
constexpr double smallest_mesh = 1e-90;

void check_range(const Vec3& p, const char* what) {
  if (!(p.cwiseAbs().maxCoeff() < largest_coordinate))
    throw InvalidArgument(std::string(what) +
                          " has a coordinate beyond 1e100 in magnitude, where the distance trees' products overflow; "
                          "measure in a frame of the data (ffit/kernel/frame.h)");
}

} // namespace

// ---- point sets -------------------------------------------------------------------------------

// The tree holds the points in Morton order (z-order of their coordinates quantized to 21 bits
// over their bounding box): in the input's order (a scan's points by area, at random) every
// step of the tree's building and of its queries reached across the whole array, and beyond the
// caches that cost the set-up of 5,000,000 points 12 times its 1,000,000 points' kd-tree. The
// answers name the points by their index in the input.
namespace {

Vec3 as_vec3(const Point& p) { return to_eigen(p); }
const Vec3& as_vec3(const Vec3& p) { return p; }
const Point& as_point(const Point& p) { return p; }
Point as_point(const Vec3& p) { return to_point(p); }

template <class P>
LargeVector<std::size_t> morton_order(const std::vector<P>& points) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const P& p : points) lo = lo.cwiseMin(as_vec3(p)), hi = hi.cwiseMax(as_vec3(p));
  const Vec3 extent = (hi - lo).cwiseMax(Vec3::Constant(1e-300));
  // the 21 bits of x spread to every third bit
  const auto spread = [](std::uint64_t x) {
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffULL;
    x = (x | x << 16) & 0x1f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
  };
  LargeVector<std::pair<std::uint64_t, std::size_t>> keyed(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 t = ((as_vec3(points[i]) - lo).cwiseQuotient(extent) * 2097151.0)
                       .cwiseMax(Vec3::Zero())
                       .cwiseMin(Vec3::Constant(2097151.0));
    keyed[i] = {spread(static_cast<std::uint64_t>(t.x())) | spread(static_cast<std::uint64_t>(t.y())) << 1 |
                    spread(static_cast<std::uint64_t>(t.z())) << 2,
                i};
  }
  std::sort(keyed.begin(), keyed.end());
  LargeVector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < keyed.size(); ++i) order[i] = keyed[i].second;
  return order;
}

} // namespace

struct PointSetDistance::Impl {
  using PointMap = CGAL::Pointer_property_map<Point>::type;
  using Traits = CGAL::Search_traits_adapter<std::size_t, PointMap, CGAL::Search_traits_3<Kernel>>;
  using Search = CGAL::Orthogonal_k_neighbor_search<Traits>;
  using Tree = Search::Tree;

  LargeVector<std::size_t> input_index; // of each point in the tree's (Morton) order
  LargeVector<std::size_t> position;    // in that order of each input point
  LargeVector<Point> points;            // in that order
  PointMap map;
  Tree tree;

  template <class P>
  explicit Impl(const std::vector<P>& input)
      : input_index(morton_order(input)),
        position(input.size()),
        points(sorted(input, input_index)),
        map(points.data()),
        tree(boost::counting_iterator<std::size_t>(0), boost::counting_iterator<std::size_t>(points.size()),
             Tree::Splitter(), Traits(map)) {
    for (std::size_t k = 0; k < input_index.size(); ++k) position[input_index[k]] = k;
    tree.build(); // build now: later const queries must not race to build it
  }

  template <class P>
  static LargeVector<Point> sorted(const std::vector<P>& input, const LargeVector<std::size_t>& order) {
    LargeVector<Point> out;
    out.reserve(input.size());
    for (std::size_t i : order) out.push_back(as_point(input[i]));
    return out;
  }
};

namespace {

template <class P>
const std::vector<P>& checked_points(const std::vector<P>& points) {
  if (points.empty()) throw InvalidArgument("a point-set distance needs at least one point");
  for (const P& p : points) check_range(as_vec3(p), "a point of a point-set distance");
  return points;
}

} // namespace

PointSetDistance::PointSetDistance(std::vector<Point> points) : impl_(std::make_unique<Impl>(checked_points(points))) {}
PointSetDistance::PointSetDistance(const std::vector<Vec3>& points)
    : impl_(std::make_unique<Impl>(checked_points(points))) {}
PointSetDistance::~PointSetDistance() = default;

Closest PointSetDistance::closest(const Vec3& q) const {
  count_query();
  check_range(q, "a distance query");
  Impl::Search::Distance metric(impl_->map);
  Impl::Search search(impl_->tree, to_point(q), 1, 0, true, metric);
  const auto& hit = *search.begin();
  Closest c;
  c.index = impl_->input_index[hit.first];
  c.point = to_eigen(impl_->points[hit.first]);
  c.distance = (c.point - q).norm();
  return c;
}

std::vector<std::size_t> PointSetDistance::nearest(const Vec3& q, std::size_t k) const {
  check_range(q, "a neighbour query");
  Impl::Search::Distance metric(impl_->map);
  Impl::Search search(impl_->tree, to_point(q), static_cast<unsigned int>(k), 0, true, metric);
  std::vector<std::size_t> out;
  for (const auto& hit : search) out.push_back(impl_->input_index[hit.first]);
  return out;
}

std::vector<std::size_t> PointSetDistance::within(const Vec3& q, double radius) const {
  check_range(q, "a neighbour query");
  const CGAL::Fuzzy_sphere<Impl::Traits> sphere(to_point(q), radius, 0.0, Impl::Traits(impl_->map));
  std::vector<std::size_t> found;
  impl_->tree.search(std::back_inserter(found), sphere);
  // the sphere's border is fuzzy even without fuzziness: keep exactly those within
  std::vector<std::size_t> out;
  for (std::size_t k : found)
    if (!((to_eigen(impl_->points[k]) - q).norm() > radius)) out.push_back(impl_->input_index[k]);
  return out;
}

Vec3 PointSetDistance::point(std::size_t i) const { return to_eigen(impl_->points[impl_->position.at(i)]); }

std::vector<std::size_t> PointSetDistance::spatial_order() const {
  return {impl_->input_index.begin(), impl_->input_index.end()};
}

std::size_t PointSetDistance::size() const { return impl_->points.size(); }

// ---- meshes -----------------------------------------------------------------------------------

struct MeshDistance::Impl {
  using Iterator = std::vector<Triangle>::const_iterator;
  using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

  std::vector<Triangle> triangles;
  std::vector<std::size_t> face_of; // input face index of each triangle
  Tree tree;

  explicit Impl(const Geometry& g) {
    triangles.reserve(g.faces.size());
    for (std::size_t i = 0; i < g.faces.size(); ++i) {
      const Face& f = g.faces[i];
      const Point &a = g.points[f[0]], &b = g.points[f[1]], &c = g.points[f[2]];
      for (const Point* p : {&a, &b, &c}) check_range(to_eigen(*p), "a vertex of a mesh distance");
      if (CGAL::collinear(a, b, c)) continue;
      triangles.emplace_back(a, b, c);
      face_of.push_back(i);
    }
    if (triangles.empty()) throw InvalidArgument("a mesh distance needs at least one non-degenerate face");
    double size = 0;
    for (const Triangle& t : triangles)
      for (int k = 0; k < 3; ++k)
        size = std::max(size, (to_eigen(t[(k + 1) % 3]) - to_eigen(t[k])).cwiseAbs().maxCoeff());
    if (size < smallest_mesh)
      throw InvalidArgument(
          "a mesh distance's triangles are all below 1e-90 in size, where the distance tree's products underflow; "
          "measure in a frame of the data (ffit/kernel/frame.h)");
    tree.insert(triangles.cbegin(), triangles.cend());
    tree.build();
    // the closest-point search starts from the nearest of the mesh's vertices (each with a
    // triangle of it; the search tree copies them), not from a point of every triangle: half the
    // points in a grid-like mesh, and a faster build
    std::vector<char> seen(g.points.size(), 0);
    std::vector<Tree::Point_and_primitive_id> hints;
    hints.reserve(g.points.size());
    for (std::size_t k = 0; k < triangles.size(); ++k) {
      const Face& f = g.faces[face_of[k]];
      for (int j = 0; j < 3; ++j)
        if (!seen[f[j]])
          seen[f[j]] = 1, hints.emplace_back(g.points[f[j]], triangles.cbegin() + static_cast<std::ptrdiff_t>(k));
    }
    tree.accelerate_distance_queries(hints.cbegin(), hints.cend());
  }
};

MeshDistance::MeshDistance(const Geometry& g) : impl_(std::make_unique<Impl>(g)) {}
MeshDistance::MeshDistance(const Mesh& mesh) : MeshDistance(to_geometry(mesh)) {}
MeshDistance::~MeshDistance() = default;
std::size_t MeshDistance::face_count() const { return impl_->triangles.size(); }

Closest MeshDistance::closest(const Vec3& q) const {
  count_query();
  check_range(q, "a distance query");
  const Point query = to_point(q);
  const auto hit = impl_->tree.closest_point_and_primitive(query);
  Closest c;
  c.point = to_eigen(hit.first);
  c.distance = (c.point - q).norm();
  c.index = impl_->face_of[static_cast<std::size_t>(hit.second - impl_->triangles.cbegin())];
  return c;
}

std::vector<std::size_t> hilbert_order(const std::vector<Vec3>& points) {
  std::vector<std::size_t> order(points.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  // sort the indices by their points (a property map from index to point)
  std::vector<Point> p;
  p.reserve(points.size());
  for (const Vec3& x : points) p.push_back(to_point(x));
  using Map = CGAL::Pointer_property_map<Point>::type;
  using Traits = CGAL::Spatial_sort_traits_adapter_3<Kernel, Map>;
  CGAL::spatial_sort(order.begin(), order.end(), Traits(CGAL::make_property_map(p)));
  return order;
}

std::unique_ptr<DistanceField> make_distance_field(const Geometry& g) {
  if (g.is_mesh() && has_area(g)) return std::make_unique<MeshDistance>(g);
  return std::make_unique<PointSetDistance>(g.points);
}

// ---- quadrature and MDHD ----------------------------------------------------------------------

double QuadratureRule::total_weight() const {
  double sum = 0;
  for (double w : weights) sum += w;
  return sum;
}

namespace {
double face_area(const Geometry& A, const Face& f) {
  const Vec3 a = to_eigen(A.points[f[0]]), b = to_eigen(A.points[f[1]]), c = to_eigen(A.points[f[2]]);
  return 0.5 * (b - a).cross(c - a).norm();
}
} // namespace

std::vector<double> vertex_areas(const Geometry& A) {
  std::vector<double> w(A.points.size(), 0.0);
  for (const Face& f : A.faces) {
    const double third = face_area(A, f) / 3;
    for (std::uint32_t v : f) w[v] += third;
  }
  return w;
}

QuadratureRule quadrature(const Geometry& A, Quadrature rule) {
  QuadratureRule q;
  if (!A.is_mesh()) {
    q.points.reserve(A.points.size());
    for (const Point& p : A.points) q.points.push_back(to_eigen(p));
    q.weights.assign(A.points.size(), 1.0);
    return q;
  }
  if (rule == Quadrature::vertices) {
    const std::vector<double> w = vertex_areas(A);
    for (std::size_t i = 0; i < w.size(); ++i)
      if (w[i] > 0) {
        q.points.push_back(to_eigen(A.points[i]));
        q.weights.push_back(w[i]);
      }
    return q;
  }
  std::unordered_map<std::uint64_t, std::size_t> edge_index;
  for (const Face& f : A.faces) {
    const double third = face_area(A, f) / 3;
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = std::min(f[k], f[(k + 1) % 3]), b = std::max(f[k], f[(k + 1) % 3]);
      const std::uint64_t key = (static_cast<std::uint64_t>(a) << 32) | b;
      const auto [it, inserted] = edge_index.emplace(key, q.points.size());
      if (inserted) {
        q.points.push_back(0.5 * (to_eigen(A.points[a]) + to_eigen(A.points[b])));
        q.weights.push_back(0);
      }
      q.weights[it->second] += third;
    }
  }
  return q;
}

QuadratureRule quadrature(const Mesh& A, Quadrature rule) {
  if (rule != Quadrature::vertices) return quadrature(to_geometry(A), rule);
  // vertex weights straight from the mesh: a third of each incident face's area (no copy into a
  // soup, no normals; this runs once per objective evaluation)
  std::vector<double> w(A.number_of_vertices() + A.number_of_removed_vertices(), 0.0);
  for (Mesh::Face_index f : A.faces()) {
    const Mesh::Halfedge_index h = A.halfedge(f);
    const Mesh::Vertex_index a = A.target(h), b = A.target(A.next(h)), c = A.target(A.next(A.next(h)));
    const Vec3 pa = to_eigen(A.point(a)), pb = to_eigen(A.point(b)), pc = to_eigen(A.point(c));
    const double third = 0.5 * (pb - pa).cross(pc - pa).norm() / 3;
    w[a] += third, w[b] += third, w[c] += third;
  }
  QuadratureRule q;
  q.points.reserve(A.number_of_vertices());
  q.weights.reserve(A.number_of_vertices());
  for (Mesh::Vertex_index v : A.vertices())
    if (w[v] > 0) {
      q.points.push_back(to_eigen(A.point(v)));
      q.weights.push_back(w[v]);
    }
  return q;
}

QuadratureRule quadrature(const FeatureTemplate& tmpl, const PartLayout& part) {
  std::vector<Vec3> p;
  tmpl.points(part.samples, p);
  std::vector<double> w(p.size(), 0.0);
  for (const Face& f : part.faces) {
    const double third = 0.5 * (p[f[1]] - p[f[0]]).cross(p[f[2]] - p[f[0]]).norm() / 3;
    for (std::uint32_t v : f) w[v] += third;
  }
  QuadratureRule q;
  q.points.reserve(p.size());
  q.weights.reserve(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    if (w[i] > 0) {
      q.points.push_back(p[i]);
      q.weights.push_back(w[i]);
    }
  return q;
}

double mdhd(const QuadratureRule& A, const DistanceField& B, double cap, std::vector<Closest>* closest) {
  const double total = A.total_weight();
  if (!(total > 0)) throw InvalidArgument("M(A, B) needs an A with positive area or at least one point");
  // the queries in parallel, by index; the sum in order (the same on any number of threads)
  std::vector<Closest> own;
  std::vector<Closest>& found = closest ? *closest : own;
  found.resize(A.points.size());
  parallel_for(A.points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) found[i] = B.closest(A.points[i]);
  });
  double sum = 0;
  for (std::size_t i = 0; i < A.points.size(); ++i) sum += A.weights[i] * std::min(found[i].distance, cap);
  return sum / total;
}

double mdhd(const Geometry& A, const DistanceField& B, const MdhdOptions& options) {
  return mdhd(quadrature(A, options.rule), B, options.cap);
}

double mdhd(const Mesh& A, const DistanceField& B, const MdhdOptions& options) {
  return mdhd(quadrature(A, options.rule), B, options.cap);
}

double mdhd(const Geometry& A, const Geometry& B, const MdhdOptions& options) {
  return mdhd(A, *make_distance_field(B), options);
}

// ---- per-point distances, sigma, Hausdorff ----------------------------------------------------

std::vector<double> point_distances(const std::vector<Point>& points, const DistanceField& B) {
  std::vector<double> d(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) d[i] = B.distance(to_eigen(points[i]));
  return d;
}

double sigma(const std::vector<double>& d) {
  if (d.size() < 2) throw InvalidArgument("sigma needs at least two distances");
  double sum = 0;
  for (double x : d) sum += x * x;
  return std::sqrt(sum / static_cast<double>(d.size() - 1));
}

double sigma(const std::vector<Point>& region, const Mesh& template_inner) {
  return sigma(point_distances(region, MeshDistance(template_inner)));
}

std::vector<Vec3> surface_samples(const Geometry& A, double spacing) {
  std::vector<Vec3> samples;
  samples.reserve(A.points.size());
  for (const Point& p : A.points) samples.push_back(to_eigen(p));
  if (!(spacing > 0)) return samples;
  for (const Face& f : A.faces) {
    const Vec3 a = to_eigen(A.points[f[0]]), b = to_eigen(A.points[f[1]]), c = to_eigen(A.points[f[2]]);
    const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    // A grid of edge length longest/k leaves no point farther than longest/k from a sample.
    const int k = std::min(64, static_cast<int>(std::ceil(longest / spacing)));
    for (int i = 0; i <= k; ++i)
      for (int j = 0; i + j <= k; ++j) {
        if ((i == 0 && j == 0) || (i == k && j == 0) || (i == 0 && j == k)) continue; // vertices
        samples.push_back(a + (b - a) * (static_cast<double>(i) / k) + (c - a) * (static_cast<double>(j) / k));
      }
  }
  return samples;
}

double directed_hausdorff(const Geometry& A, const DistanceField& B, double spacing, HausdorffSampling* sampling,
                          std::size_t budget) {
  double h = 0;
  std::size_t taken = 0;
  const auto sample = [&](const Vec3& p) {
    h = std::max(h, B.distance(p));
    if ((++taken & 0xffff) == 0) throw_if_stop_requested();
  };
  for (const Point& p : A.points) sample(to_eigen(p));
  double achieved = 0;
  if (A.is_mesh() && spacing > 0) {
    std::vector<double> longest(A.faces.size());
    for (std::size_t f = 0; f < A.faces.size(); ++f) {
      const Vec3 a = to_eigen(A.points[A.faces[f][0]]), b = to_eigen(A.points[A.faces[f][1]]),
                 c = to_eigen(A.points[A.faces[f][2]]);
      longest[f] = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
    }
    // a face of k subdivisions an edge takes (k + 1)(k + 2)/2 - 3 samples besides its corners
    const auto subdivisions = [](double edge, double h) { return std::max(1.0, std::min(std::ceil(edge / h), 1e6)); };
    const double room = static_cast<double>(budget > A.points.size() ? budget - A.points.size() : 0);
    // a face of edge e takes about (e / h)^2 / 2 samples: the spacing the budget allows, to start
    double area_units = 0;
    for (double e : longest) area_units += 0.5 * e * e;
    double h_face = std::max(spacing, std::sqrt(area_units / std::max(room, 1.0)) * 0.5);
    for (int round = 0; round < 200; ++round) {
      double total = 0;
      for (double e : longest) {
        const double k = subdivisions(e, h_face);
        total += (k + 1) * (k + 2) / 2 - 3;
      }
      if (total <= room) break;
      h_face *= std::max(1.01, std::sqrt(total / std::max(room, 1.0)));
    }
    for (std::size_t f = 0; f < A.faces.size(); ++f) {
      const Vec3 a = to_eigen(A.points[A.faces[f][0]]), b = to_eigen(A.points[A.faces[f][1]]),
                 c = to_eigen(A.points[A.faces[f][2]]);
      const int k = static_cast<int>(subdivisions(longest[f], h_face));
      achieved = std::max(achieved, longest[f] / k);
      // a grid of edge length longest/k leaves no point farther than longest/k from a sample
      for (int i = 0; i <= k; ++i)
        for (int j = 0; i + j <= k; ++j) {
          if ((i == 0 && j == 0) || (i == k && j == 0) || (i == 0 && j == k)) continue; // corners
          sample(a + (b - a) * (static_cast<double>(i) / k) + (c - a) * (static_cast<double>(j) / k));
        }
    }
  }
  if (sampling) {
    sampling->spacing = achieved;
    sampling->samples = taken;
  }
  return h;
}

double default_hausdorff_spacing(const Geometry& A, const Geometry& B) {
  return 0.005 * std::max(bounding_diagonal(A.points), bounding_diagonal(B.points));
}

double hausdorff(const Geometry& A, const Geometry& B, double spacing) {
  if (!(spacing > 0)) spacing = default_hausdorff_spacing(A, B);
  return std::max(directed_hausdorff(A, *make_distance_field(B), spacing),
                  directed_hausdorff(B, *make_distance_field(A), spacing));
}

} // namespace ffit
