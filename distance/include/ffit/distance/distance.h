/// \file
/// Distances between scans and templates (docs/templates.md, "Distances"): the Mean Directed
/// Hausdorff Distance `M(A, B)`, area-weighted over the triangles of A; per-point distances;
/// the recognition measure `sigma`; the symmetric Hausdorff distance.
///
/// B is held by a `DistanceField` that builds its search structure once (a kd-tree for a point
/// set, a CGAL AABB tree for a mesh) and answers closest-point queries for many evaluations:
/// the hot path of every fit. The structures stay behind a pointer to an implementation, so
/// this header includes no CGAL search headers.
#pragma once

#include <atomic>
#include <cstddef>
#include <limits>
#include <memory>
#include <vector>

#include "ffit/kernel/distance_field.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// Distance to the nearest point of a point set (CGAL kd-tree, sliding-midpoint splits).
class PointSetDistance final : public DistanceField {
 public:
  /// \pre `points` is not empty.
  explicit PointSetDistance(std::vector<Point> points);
  /// The same from Eigen points, without a copy of them as CGAL points first (at millions of
  /// points a copy is a large array to fault in). \pre `points` is not empty.
  explicit PointSetDistance(const std::vector<Vec3>& points);
  ~PointSetDistance() override;
  Closest closest(const Vec3& query) const override;
  /// Indices of the `k` nearest points to `query`, nearest first (fewer if the set is smaller).
  std::vector<std::size_t> nearest(const Vec3& query, std::size_t k) const;
  /// Indices of the points within `radius` of `query` (a CGAL Fuzzy_sphere search with no
  /// fuzziness), in no particular order.
  std::vector<std::size_t> within(const Vec3& query, double radius) const;
  /// The point with index `i`.
  Vec3 point(std::size_t i) const;
  /// The points' indices in the tree's own order, a Morton (z-)order of their coordinates:
  /// queries asked in this order find the tree's nodes and points still in cache.
  std::vector<std::size_t> spatial_order() const;
  /// The number of points.
  std::size_t size() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Distance to the nearest point of a triangle mesh or soup (CGAL AABB tree with accelerated
/// distance queries). Degenerate (collinear) triangles are left out of the tree.
class MeshDistance final : public DistanceField {
 public:
  /// \pre `geometry` has at least one non-degenerate face.
  explicit MeshDistance(const Geometry& geometry);
  /// \pre `mesh` has at least one non-degenerate face.
  explicit MeshDistance(const Mesh& mesh);
  ~MeshDistance() override;
  Closest closest(const Vec3& query) const override;
  /// Number of triangles in the tree (the non-degenerate faces).
  std::size_t face_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The indices of `points` in Hilbert order (CGAL::spatial_sort): queries asked in this order
/// find the tree's nodes still in cache (bench_queries: a fifth to a half cheaper than random order).
std::vector<std::size_t> hilbert_order(const std::vector<Vec3>& points);

/// The distance field of a geometry: the mesh back end if it has non-degenerate faces, else
/// the point-set back end.
std::unique_ptr<DistanceField> make_distance_field(const Geometry& geometry);

/// How `M(A, B)` integrates over the triangles of A.
enum class Quadrature {
  vertices, ///< each vertex weighted by a third of its faces' area (exact for linear integrands)
  midpoints ///< edge midpoints, each weighted by a third of its faces' area (exact for quadratics)
};

/// Points of A and their weights. For a mesh the weights are areas and sum to A's area; for a
/// point set every point weighs 1 (a plain mean: a point set has no area).
struct QuadratureRule {
  std::vector<Vec3> points;    ///< the rule's points
  std::vector<double> weights; ///< their weights
  /// The sum of the weights.
  double total_weight() const;
};

/// The rule of a geometry.
QuadratureRule quadrature(const Geometry& A, Quadrature rule = Quadrature::vertices);

/// A third of the area of each vertex's faces, one value per point of A (0 for a vertex on no
/// face): the weights of the `vertices` rule, in A's vertex order.
std::vector<double> vertex_areas(const Geometry& A);
/// The rule of a mesh.
QuadratureRule quadrature(const Mesh& A, Quadrature rule = Quadrature::vertices);
/// The vertex rule of one part of a template digitized by `part`, straight from the template's
/// samples: the same points and weights as `quadrature(tmpl.digitize(...).inner)` without
/// building the mesh (an objective evaluation's cost is then its distance queries).
QuadratureRule quadrature(const FeatureTemplate& tmpl, const PartLayout& part);

/// Options of `mdhd`.
struct MdhdOptions {
  Quadrature rule = Quadrature::vertices;               ///< quadrature over A's triangles
  double cap = std::numeric_limits<double>::infinity(); ///< each distance is min(d, cap) (data units)
};

/// `M(A, B) = (integral over A of min(d(p, B), cap) dA) / area(A)`, the weighted mean over the
/// rule's points. `closest` (if given) receives the query answer of every rule point.
/// \pre `A` has a positive total weight.
double mdhd(const QuadratureRule& A, const DistanceField& B, double cap = std::numeric_limits<double>::infinity(),
            std::vector<Closest>* closest = nullptr);
/// `M(A, B)` of a geometry A (point set: a plain mean; mesh: area-weighted).
double mdhd(const Geometry& A, const DistanceField& B, const MdhdOptions& options = {});
/// `M(A, B)` of a mesh A.
double mdhd(const Mesh& A, const DistanceField& B, const MdhdOptions& options = {});
/// One-off `M(A, B)`: builds B's field for this one call.
double mdhd(const Geometry& A, const Geometry& B, const MdhdOptions& options = {});

/// The distance from each point to B, in order.
std::vector<double> point_distances(const std::vector<Point>& points, const DistanceField& B);

/// `sigma = sqrt(sum_j d_j^2 / (n - 1))` (docs/templates.md, "Recognition measure").
/// \pre `d.size() >= 2`.
double sigma(const std::vector<double>& d);
/// `sigma` of a region's points against a dense template mesh `T^I` (exact, via an AABB tree).
double sigma(const std::vector<Point>& region, const Mesh& template_inner);

/// Samples of a geometry for Hausdorff distances: every point, and for a mesh a barycentric grid
/// on each face fine enough that every point of a face is within `spacing` of a sample
/// (at most 64 subdivisions per edge).
std::vector<Vec3> surface_samples(const Geometry& A, double spacing);

/// How finely `directed_hausdorff` sampled A.
struct HausdorffSampling {
  double spacing = 0;      ///< achieved: every point of A lies within this of a sample (0 for a point set: exact)
  std::size_t samples = 0; ///< samples taken (A's points included)
};

/// The most samples of A `directed_hausdorff` takes by default: where the spacing asked would
/// take more, it grows until they fit (and `HausdorffSampling::spacing` says by how much).
constexpr std::size_t hausdorff_sample_budget = 10'000'000;

/// `max over A of d(a, B)` over A's points and, for a mesh, a barycentric grid on each face with
/// edges of at most `spacing` (or the coarser spacing the budget allows): a lower bound that is
/// exact up to the achieved spacing (the distance is 1-Lipschitz), reported in `sampling`.
/// Polls the stop flag (stop.h).
double directed_hausdorff(const Geometry& A, const DistanceField& B, double spacing,
                          HausdorffSampling* sampling = nullptr, std::size_t budget = hausdorff_sample_budget);

/// Symmetric Hausdorff distance `max(h(A, B), h(B, A))`, exact up to `spacing` (or what the
/// budget allows). `spacing <= 0` picks `default_hausdorff_spacing(A, B)`.
double hausdorff(const Geometry& A, const Geometry& B, double spacing = 0);

/// 1/200 of the larger bounding-box diagonal of A and B.
double default_hausdorff_spacing(const Geometry& A, const Geometry& B);

} // namespace ffit
