// Preparing a region for fitting: the points detached from it left out, a centred frame, the
// isolated points, noise and spacing, the robust base plane and the patch.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include <Eigen/Eigenvalues>

#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/distance/sampling.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/control.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/large_buffer.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"

namespace ffit {
namespace {

// Least-squares plane through the selected points: centroid and the normal (smallest eigenvector),
// with the in-plane major axis. Returns the eigenvalues in ascending order through `eig`.
Pose pca_plane(const std::vector<Vec3>& pts, const std::vector<char>& use, Vec3* eig = nullptr) {
  Vec3 c = Vec3::Zero();
  double n = 0;
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) c += pts[i], n += 1;
  c /= std::max(n, 1.0);
  Mat3 C = Mat3::Zero();
  for (std::size_t i = 0; i < pts.size(); ++i)
    if (use[i]) C += (pts[i] - c) * (pts[i] - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C / std::max(n, 1.0));
  if (eig) *eig = es.eigenvalues();
  return Pose::from_axes(c, es.eigenvectors().col(0), es.eigenvectors().col(2));
}

// The noise across a height field: for every `stride`-th point, a least-squares quadric
// z = f(x, y) in the base plane's frame through the points within 6 spacings of it in the plane,
// the point itself left out, and the point's residual from it; the MAD of those residuals,
// corrected for the quadric's own error at the point (6 coefficients from m points: a variance
// of about 6 / m of the noise's). Near neighbours in 3-D are the ones at similar heights, which
// is why the 3-D estimate runs low where the noise exceeds the spacing (4 times at noise 3% of a
// 16 x 16 patch of 8,000 points); neighbours in the plane are not chosen by height. 0 where too
// few points have neighbours enough.
double height_field_noise(const std::vector<Vec3>& points, const std::vector<char>& outlier, const Pose& base,
                          double spacing, std::size_t stride) {
  const double R = 6 * spacing;
  if (!(R > 0)) return 0;
  const Vec3 e1 = base.axis(), e2 = base.v(), n = base.normal();
  LargeVector<Vec3> local(points.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3 d = points[i] - base.center;
    local[i] = Vec3(d.dot(e1), d.dot(e2), d.dot(n));
    if (!outlier[i]) lo = lo.cwiseMin(local[i].head<2>()), hi = hi.cwiseMax(local[i].head<2>());
  }
  if (!(hi.x() > lo.x() && hi.y() > lo.y())) return 0;
  const double cell = std::max({R, (hi.x() - lo.x()) / 2048, (hi.y() - lo.y()) / 2048});
  const int nx = static_cast<int>((hi.x() - lo.x()) / cell) + 1, ny = static_cast<int>((hi.y() - lo.y()) / cell) + 1;
  const auto cell_of = [&](const Vec3& p) {
    return std::pair<int, int>(std::clamp(static_cast<int>((p.x() - lo.x()) / cell), 0, nx - 1),
                               std::clamp(static_cast<int>((p.y() - lo.y()) / cell), 0, ny - 1));
  };
  // the points by cell (a counting sort)
  std::vector<std::size_t> first(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny) + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!outlier[i]) {
      const auto [x, y] = cell_of(local[i]);
      ++first[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(x) + 1];
    }
  for (std::size_t c = 1; c < first.size(); ++c) first[c] += first[c - 1];
  LargeVector<std::size_t> members(first.back());
  std::vector<std::size_t> fill(first.begin(), first.end() - 1);
  for (std::size_t i = 0; i < points.size(); ++i)
    if (!outlier[i]) {
      const auto [x, y] = cell_of(local[i]);
      members[fill[static_cast<std::size_t>(y) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(x)]++] = i;
    }
  // every stride-th point's quadric, independently: in parallel, results by probe, gathered in order
  const std::size_t probes = (points.size() + stride - 1) / stride;
  std::vector<double> residual(probes, -1.0), count(probes, 0.0); // (-1: no quadric)
  parallel_for(
      probes,
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t at = begin; at < end; ++at) {
          const std::size_t i = at * stride;
          if (outlier[i]) continue;
          const Vec3& p = local[i];
          const auto [cx, cy] = cell_of(p);
          Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
          Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
          std::size_t m = 0;
          for (int y = std::max(cy - 1, 0); y <= std::min(cy + 1, ny - 1); ++y)
            for (int x = std::max(cx - 1, 0); x <= std::min(cx + 1, nx - 1); ++x) {
              const std::size_t c =
                  static_cast<std::size_t>(y) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(x);
              for (std::size_t k = first[c]; k < first[c + 1]; ++k) {
                const std::size_t j = members[k];
                if (j == i) continue;
                const double u = (local[j].x() - p.x()) / R, v = (local[j].y() - p.y()) / R;
                if (u * u + v * v > 1) continue;
                Eigen::Matrix<double, 6, 1> row;
                row << 1, u, v, u * u, u * v, v * v;
                for (int col = 0; col < 6; ++col) // (the lower half: all LDLT reads)
                  for (int at_row = col; at_row < 6; ++at_row) A(at_row, col) += row[at_row] * row[col];
                b += row * local[j].z();
                ++m;
              }
            }
          if (m < 12) continue;
          const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
          if (ldlt.info() != Eigen::Success) continue;
          const Eigen::Matrix<double, 6, 1> coef = ldlt.solve(b);
          if (!coef.allFinite()) continue;
          residual[at] = std::abs(p.z() - coef[0]); // the quadric at the point itself (u = v = 0)
          count[at] = static_cast<double>(m);
        }
      },
      64);
  std::vector<double> residuals, counts;
  for (std::size_t at = 0; at < probes; ++at)
    if (residual[at] >= 0) residuals.push_back(residual[at]), counts.push_back(count[at]);
  if (residuals.size() < 20) return 0;
  return 1.4826 * median(residuals) / std::sqrt(1 + 6 / median(counts));
}

} // namespace

// Points farther than this many median distances from the region's median are detached from it
// where an empty gap parts them from the scan (`attached_points`): glitches, sentinels, another
// object; they neither set the frame nor count as the region's.
constexpr double detached_distance = 20;
// Beyond `detached_distance`, the scan goes on as long as each point lies within this factor of
// the distance of the farthest one before it.
constexpr double detached_gap = 2;

namespace {

// Which points belong to the region: every point within `detached_distance` median distances of
// the median, and beyond that every point the scan reaches without a gap (each within
// `detached_gap` times the distance of the farthest point before it). Points inside the scan's
// extent are data, however densely a part of it is sampled (a dense cluster of most of the
// points makes the median distance small); what lies beyond an empty gap as wide as the scan
// itself is detached.
std::vector<char> attached_points(const std::vector<Point>& points, const Frame& robust) {
  const double limit = detached_distance * robust.scale;
  std::vector<double> distance(points.size()), beyond;
  double reach = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    distance[i] = safe_distance(to_eigen(points[i]), robust.offset);
    if (distance[i] <= limit)
      reach = std::max(reach, distance[i]);
    else
      beyond.push_back(distance[i]);
  }
  std::sort(beyond.begin(), beyond.end());
  for (double d : beyond) {
    if (!(d <= detached_gap * reach)) break;
    reach = d;
  }
  std::vector<char> in(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) in[i] = distance[i] <= reach;
  return in;
}

// The region's points kept where a dense part is thinned (`thin_dense_parts`), the surface's
// typical 10th-neighbour distance taken from every `stride`-th point's (`surface_sampling`).
// Empty where nothing is thinned.
std::vector<std::size_t> dense_parts_thinned(const std::vector<Vec3>& points, const LargeVector<double>& kth,
                                             std::size_t stride) {
  std::vector<Vec3> at;
  std::vector<double> sample;
  for (std::size_t i = 0; i < kth.size(); i += stride) at.push_back(points[i]), sample.push_back(kth[i]);
  const SurfaceSampling sampling = surface_sampling(at, sample);
  return sampling.dense_parts ? thin_dense_parts(points, kth, sampling.kth) : std::vector<std::size_t>{};
}

Region set_up(const Geometry& g, const std::string& source, Engine engine, const Geometry* surface, bool thin);

// The region set up again from the points of `g` kept where `r`'s dense parts were thinned
// (`kept`: indices of `r.points`), with the counts of both passes and the input index of each point.
Region thinned_region(const Geometry& g, const Region& r, const std::vector<std::size_t>& kept,
                      const std::string& source, Engine engine, const Geometry* surface) {
  const auto input_index = [&](std::size_t i) -> std::size_t { return r.source.empty() ? i : r.source[i]; };
  Geometry fewer;
  fewer.points.reserve(kept.size());
  for (std::size_t i : kept) {
    fewer.points.push_back(g.points[input_index(i)]);
    if (g.has_normals()) fewer.normals.push_back(g.normals[input_index(i)]);
  }
  Region out = set_up(fewer, source, engine, surface, false);
  std::vector<std::uint32_t> from(out.points.size());
  for (std::size_t m = 0; m < from.size(); ++m)
    from[m] = static_cast<std::uint32_t>(input_index(kept[out.source.empty() ? m : out.source[m]]));
  out.source = std::move(from);
  out.detached += r.detached;
  out.thinned = r.points.size() - kept.size();
  return out;
}

// prepare_region's work, inside its controlled call; `thin`: whether dense parts may be thinned
// (once: the thinned points are set up again without it).
Region set_up(const Geometry& g, const std::string& source, Engine engine, const Geometry* surface, bool thin) {
  require_engine(engine);
  check_geometry(g, source); // (as a file's points are checked)
  if (g.points.size() < 10)
    throw InvalidInput(source, "a region needs at least 10 points, got " + std::to_string(g.points.size()));
  if (g.points.size() > std::numeric_limits<std::uint32_t>::max()) // (Region::source holds 32-bit indices)
    throw InvalidInput(source, "holds " + std::to_string(g.points.size()) +
                                   " points, more than a region holds (4,294,967,295): give a smaller region");
  Region r;
  // The frame: the centroid and RMS radius of the points attached to the region (within
  // `detached_distance` median distances of the median, or reached from there without a gap), so
  // that glitches far off neither move nor stretch it; formed in units of the median distance
  // where the data's magnitude could overflow a square.
  const Frame robust = robust_frame(g.points);
  if (!(robust.scale > 0)) throw InvalidInput(source, "all points of the region are identical");
  check_far_points(g.points, robust, source);
  const bool moderate = robust.scale > 1e-100 && robust.scale < 1e100;
  const double unit = moderate ? 1.0 : robust.scale;
  Vec3 c = Vec3::Zero();
  std::size_t near = 0;
  const std::vector<char> in_frame = attached_points(g.points, robust);
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if (!in_frame[i]) continue;
    c += moderate ? to_eigen(g.points[i]) : robust.to_local(to_eigen(g.points[i]));
    ++near;
  }
  c /= static_cast<double>(near);
  double rms = 0;
  for (std::size_t i = 0; i < g.points.size(); ++i)
    if (in_frame[i])
      rms += ((moderate ? to_eigen(g.points[i]) : robust.to_local(to_eigen(g.points[i]))) - c).squaredNorm();
  rms = std::sqrt(rms / static_cast<double>(near)) * unit;
  if (!moderate) c = robust.to_world(c);
  if (!(rms > 0) || !std::isfinite(rms)) throw InvalidInput(source, "all points of the region are identical");
  r.offset = c, r.scale = rms;
  // the region is its attached points: the detached ones are counted, and take no part
  r.points.reserve(near);
  const Frame frame{c, rms};
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    if (!in_frame[i]) continue;
    r.points.push_back(frame.to_local(to_eigen(g.points[i])));
    if (g.has_normals()) r.normals.push_back(to_eigen(g.normals[i]));
    if (near < g.points.size()) r.source.push_back(static_cast<std::uint32_t>(i));
  }
  r.detached = g.points.size() - near;
  if (r.points.size() < 10)
    throw InvalidInput(source, "the region holds " + std::to_string(r.points.size()) + " points besides the " +
                                   std::to_string(r.detached) + " detached from it; at least 10 are needed");
  // (Above glibc's largest mmap threshold, 32 MB, every large array is a fresh mapping whose pages
  // the system faults in, and gives back when freed: at 5,000,000 points that made the set-up grow
  // faster than n log n. Its arrays are therefore reserved once and reused, on huge pages where
  // they are ffit's own (LargeVector), the order statistics taken in place, and the trees built
  // from the points themselves.)
  const auto kd = std::make_shared<PointSetDistance>(r.points);
  report_progress(0.2);

  // Spacing and isolated points from the k nearest neighbours.
  const std::size_t k = std::min<std::size_t>(10, r.points.size() - 1);
  LargeVector<double> kth(r.points.size()), first(r.points.size());
  const std::size_t probe_stride = std::max<std::size_t>(1, r.points.size() / 3000);
  std::vector<double> probe_residual((r.points.size() + probe_stride - 1) / probe_stride, -1.0); // -1: none
  // every point's neighbours, independently: in parallel, results by index, asked in the tree's
  // own spatial order (at 1,000,000 points random order cost the pass half again as much)
  const std::vector<std::size_t> order = kd->spatial_order();
  parallel_for(
      r.points.size(),
      [&](std::size_t begin, std::size_t end) {
        for (std::size_t at = begin; at < end; ++at) {
          const std::size_t i = order[at];
          const std::vector<std::size_t> nn = kd->nearest(r.points[i], k + 1);
          first[i] = nn.size() > 1 ? (r.points[nn[1]] - r.points[i]).norm() : 0;
          kth[i] = (r.points[nn.back()] - r.points[i]).norm();
          if (i % probe_stride == 0 && nn.size() >= 6) {
            // residual of the point from the plane of its neighbours
            Vec3 m = Vec3::Zero();
            for (std::size_t j : nn) m += r.points[j];
            m /= static_cast<double>(nn.size());
            Mat3 C = Mat3::Zero();
            for (std::size_t j : nn) C += (r.points[j] - m) * (r.points[j] - m).transpose();
            const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
            probe_residual[i / probe_stride] = std::abs((r.points[i] - m).dot(es.eigenvectors().col(0)));
          }
        }
      },
      64);
  report_progress(0.7);
  if (thin) {
    const std::vector<std::size_t> kept = dense_parts_thinned(r.points, kth, probe_stride);
    if (!kept.empty()) return thinned_region(g, r, kept, source, engine, surface);
  }
  std::vector<double> residuals;
  for (double x : probe_residual)
    if (x >= 0) residuals.push_back(x);
  r.spacing = median_in_place(first);
  first.assign(kth.begin(), kth.end()); // (kth's order is needed below: its median from the spare array)
  const double typical = median_in_place(first);
  r.outlier.assign(r.points.size(), 0);
  std::size_t outliers = 0;
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    r.outlier[i] = typical > 0 && kth[i] > 2 * typical; // (typical is 0 where most points are duplicated)
    outliers += r.outlier[i];
  }
  std::vector<Vec3> inliers; // (only where some point is an outlier: else the region's own tree)
  if (outliers > 0) {
    inliers.reserve(r.points.size() - outliers);
    for (std::size_t i = 0; i < r.points.size(); ++i)
      if (!r.outlier[i]) inliers.push_back(r.points[i]);
  }
  if (surface && has_area(*surface)) {
    // a mesh's region: the distances to its surface cut to the region, in the local frame (its
    // samples are where the surface is, not what it is: a template's point between two samples
    // is not off the surface)
    Geometry local;
    local.faces = surface->faces;
    local.points.reserve(surface->points.size());
    for (const Point& p : surface->points) local.points.push_back(to_point(frame.to_local(to_eigen(p))));
    r.tree = mesh_distance(local, engine);
    r.inlier_tree = r.tree;
    r.surface_faces = local.faces.size();
  } else if (engine == Engine::cgal) {
    r.tree = kd;
    r.inlier_tree = outliers == 0 ? r.tree : std::make_shared<PointSetDistance>(std::move(inliers));
  } else {
    const auto as_points = [](const std::vector<Vec3>& from) {
      std::vector<Point> out;
      out.reserve(from.size());
      for (const Vec3& p : from) out.push_back(to_point(p));
      return out;
    };
    r.tree = point_distance(as_points(r.points), engine);
    r.inlier_tree =
        outliers == 0 ? r.tree : std::shared_ptr<const DistanceField>(point_distance(as_points(inliers), engine));
  }
  // MAD of the residuals, corrected for the point's own weight in its plane (k + 1 points, 3 dof)
  const double kk = static_cast<double>(k + 1);
  r.noise = 1.4826 * median_in_place(residuals) * std::sqrt(kk / (kk - 3));

  // Robust base plane: PCA, then refits on the points within 3 MADs of the plane.
  std::vector<char> use(r.points.size());
  for (std::size_t i = 0; i < use.size(); ++i) use[i] = !r.outlier[i];
  Vec3 eig;
  Pose plane = pca_plane(r.points, use, &eig);
  if (!(eig(1) > 1e-12 * eig(2))) throw InvalidInput(source, "the region's points are collinear");
  // (a pose's axes are computed from its rotation vector: taken once a pass, not once a point)
  LargeVector<double> res = std::move(kth), dev = std::move(first); // (their arrays again: see kd above)
  res.clear(), dev.clear();
  for (int iteration = 0; iteration < 5; ++iteration) {
    const Vec3 normal = plane.normal();
    res.clear(), dev.clear();
    for (std::size_t i = 0; i < r.points.size(); ++i)
      if (!r.outlier[i]) res.push_back((r.points[i] - plane.center).dot(normal));
    const double med = median_in_place(res); // (res's order is not needed: dev takes its values)
    for (double x : res) dev.push_back(std::abs(x - med));
    const double mad = std::max(1.4826 * median_in_place(dev), r.noise);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < r.points.size(); ++i) {
      const double x = (r.points[i] - plane.center).dot(normal);
      use[i] = !r.outlier[i] && std::abs(x - med) <= 3 * mad;
      kept += use[i];
    }
    if (kept < 10) break;
    plane = pca_plane(r.points, use);
  }
  // Orientation: with normals, the side they point to; else PCA's.
  if (!r.normals.empty()) {
    double agree = 0;
    const Vec3 normal = plane.normal();
    for (std::size_t i = 0; i < r.normals.size(); ++i)
      if (use[i]) agree += r.normals[i].dot(normal);
    if (agree < 0) plane = Pose::from_axes(plane.center, -plane.normal(), plane.axis());
  }
  r.base = plane;
  // The noise across the base plane where the region is a height field over it; where it is not
  // (a ball on a tube: the plane's disks hold both walls) that is many times the 3-D estimate,
  // which then stays. Many times the 3-D estimate is also what a dense scan gives: where the noise
  // exceeds the neighbours' reach, the 3-D estimate is bounded by that reach, about a fifth of the
  // typical k-th neighbour's distance (a bump's noise of 0.0077 read 0.0086 at 10,000 points,
  // 0.0044 at 100,000, 0.00084 at 5,000,000: a fifth of the reach each time). At its reach (above
  // an eighth of it) the across estimate is therefore taken within 8 times the reach, if it is a
  // noise a surface can have: under a tenth of the region's RMS radius (the local unit; a cloud of
  // points in a cube reads a half, noise of 3% of a square patch 0.07, the 5,000,000-point bump's
  // 0.008).
  // Clean data (a mesh's vertices: the 3-D estimate near 0, the across one the features'
  // curvature) is far below its reach and keeps the first rule.
  const double across = height_field_noise(r.points, r.outlier, plane, r.spacing, probe_stride);
  const bool at_reach = r.noise > typical / 8 && across < 8 * typical && across < 0.1;
  if (across > r.noise && (across < 8 * r.noise || at_reach)) r.noise = across;

  // The patch: the rectangle of the base plane that holds the points (0.5% and 99.5% quantiles
  // of the in-plane coordinates), turned to the in-plane direction of least area.
  LargeVector<Eigen::Vector2d> flat;
  flat.reserve(r.points.size());
  const Vec3 plane_u = plane.axis(), plane_v = plane.v();
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    if (r.outlier[i]) continue;
    const Vec3 d = r.points[i] - plane.center;
    flat.emplace_back(d.dot(plane_u), d.dot(plane_v));
  }
  double best_area = std::numeric_limits<double>::infinity(), best_angle = 0;
  for (int step = 0; step < 90; step += 2) {
    const double a = step * M_PI / 180, c = std::cos(a), s = std::sin(a);
    double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
    for (const auto& p : flat) {
      const double x = c * p.x() + s * p.y(), y = -s * p.x() + c * p.y();
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    if ((x1 - x0) * (y1 - y0) < best_area) best_area = (x1 - x0) * (y1 - y0), best_angle = a;
  }
  const Vec3 e1 = std::cos(best_angle) * plane.axis() + std::sin(best_angle) * plane.v();
  const Vec3 e2 = plane.normal().cross(e1);
  LargeVector<double> xs = std::move(res), ys = std::move(dev);
  xs.clear(), ys.clear();
  for (const auto& p : flat) {
    const Vec3 d = p.x() * plane_u + p.y() * plane_v;
    xs.push_back(d.dot(e1));
    ys.push_back(d.dot(e2));
  }
  const double x0 = quantile_in_place(xs, 0.005), x1 = quantile_in_place(xs, 0.995), y0 = quantile_in_place(ys, 0.005),
               y1 = quantile_in_place(ys, 0.995);
  r.patch.center = plane.center + 0.5 * (x0 + x1) * e1 + 0.5 * (y0 + y1) * e2;
  r.patch.reference = e1;
  r.patch.length_x = std::max(x1 - x0, 1e-6);
  r.patch.length_y = std::max(y1 - y0, 1e-6);
  r.noise = std::max(r.noise, 1e-6 * patch_size(r.patch));
  return r;
}

} // namespace

Region prepare_region(const Geometry& g, const std::string& source, Engine engine, const Geometry* surface,
                      const CallControl& control) {
  Region r;
  run_controlled(control, [&] { r = set_up(g, source, engine, surface, true); });
  return r;
}

} // namespace ffit
