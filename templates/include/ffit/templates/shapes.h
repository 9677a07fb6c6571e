/// \file
/// Generated scans with known ground truth: a template sampled by area, with seeded noise,
/// outliers and missing parts. They serve the tests, the benchmarks and the bundled samples.
#pragma once

#include <functional>

#include "ffit/kernel/stop.h" // (Interrupted, which its calls throw when a stop is asked)
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// Options of `sample_surface`.
struct ScanOptions {
  std::size_t points = 5000; ///< samples drawn by area over the surface
  double noise = 0;          ///< standard deviation of Gaussian noise along the face normal (data units)
  double outlier_fraction =
      0; ///< extra points, uniform in the bounding box grown by 5% per side, as a fraction of `points`
  /// Points for which this returns true are dropped (a missing part). Empty: nothing dropped.
  std::function<bool(const Vec3&)> missing;
  unsigned seed = 1;        ///< random seed (runs with the same seed give the same scan)
  bool with_normals = true; ///< give each sample its face's normal (outliers get none: zero)
};

/// Samples a triangle mesh by area into a point set.
Geometry sample_surface(const Mesh& mesh, const ScanOptions& options);

/// The same for a triangle soup: it need not be manifold or orientable (a Klein bottle); faces
/// without area are never drawn. At magnitudes whose squares a double cannot hold it samples in
/// the points' working frame (frame.h), the scan in their coordinates.
/// \throw InvalidArgument when no face has an area.
/// \throw Interrupted when a stop is asked.
Geometry sample_surface(const Geometry& soup, const ScanOptions& options);

/// A scan of a template: `T^I` digitized at `density` and sampled by area.
Geometry sample_template(const FeatureTemplate& tmpl, const ScanOptions& options, int density = 60);

/// An orthonormal frame along a path: the unit tangent and two unit normals, `binormal = tangent x normal`.
struct CurveFrame {
  Vec3 tangent = Vec3::UnitX();  ///< along the path
  Vec3 normal = Vec3::UnitY();   ///< across it
  Vec3 binormal = Vec3::UnitZ(); ///< `tangent x normal`
};

/// Rotation-minimizing frames along a polyline (double reflection, Wang, Juettler, Zheng and
/// Liu 2008; tangents by central differences). `closed` joins the last point to the first, with
/// the frames' twist spread along the ring so that the frame comes back to itself.
/// \throw InvalidArgument for fewer than 2 points (3 when closed) or two equal consecutive points.
std::vector<CurveFrame> rotation_minimizing_frames(const std::vector<Vec3>& centers, bool closed);

/// A tube around a polyline: a circle of `radii[i]` around each `centers[i]` in rotation-minimizing
/// frames (double reflection), `around` vertices each, joined into a triangle mesh whose faces
/// point away from the axis. `closed` joins the last circle to the first, with the frames' twist
/// spread along the ring so that it closes; an open tube has no caps.
/// \throw InvalidArgument for fewer than 2 centers (3 when closed), sizes that differ, a radius
///   that is not positive, `around` < 3, or two equal consecutive centers.
Mesh sweep_circle(const std::vector<Vec3>& centers, const std::vector<double>& radii, bool closed, int around = 32);

/// A tube of elliptic sections around a polyline: at `centers[i]` the ellipse of semi-axes
/// `radii_u[i]` along `cos(angles[i]) normal + sin(angles[i]) binormal` of the rotation-minimizing
/// frame and `radii_v[i]` square to it, otherwise as `sweep_circle` (which is this with equal radii).
/// \throw InvalidArgument as `sweep_circle`, and for sizes that differ.
Mesh sweep_ellipse(const std::vector<Vec3>& centers, const std::vector<double>& radii_u,
                   const std::vector<double>& radii_v, const std::vector<double>& angles, bool closed, int around = 32);

/// One round tube of a tree (`sample_tube_tree`): its centerline and radius.
struct TreeTube {
  std::vector<Vec3> centerline; ///< from where it leaves its parent (or from its free end)
  double radius = 1;            ///< > 0
};

/// A scan of a tree of round tubes (a branching vessel): each tube's wall sampled by area (its
/// share of `options.points` by its area, its own seed: `options.seed` plus its index), without
/// the points inside another tube (under 0.999 of its radius from its centerline), so that the
/// walls meet where the tubes do; noise, outliers (of each tube's points, in its bounding box),
/// missing parts and normals as `sample_surface`'s.
/// 	hrow InvalidArgument as `sweep_circle` for a tube's centerline or radius.
Geometry sample_tube_tree(const std::vector<TreeTube>& tubes, const ScanOptions& options);

/// The graph of `z(x, y)` over the rectangle `[x0, x1] x [y0, y1]`, an `nx x ny` grid of
/// vertices split into triangles facing +z. \throw InvalidArgument for an empty rectangle or
/// fewer than 2 x 2 vertices.
Mesh height_field(const std::function<double(double, double)>& z, double x0, double x1, double y0, double y1, int nx,
                  int ny);

/// `n` points of a helix about the z axis: radius, rise per turn, number of turns, from (radius, 0, 0).
std::vector<Vec3> helix_centerline(double radius, double pitch, double turns, int n);

/// `n` points of a closed figure eight of half-width `size` in the xy plane,
/// `(size sin t, size sin t cos t, lift cos t / 2)`: its two lobes cross over the origin `lift`
/// apart (lift = 0: the centerline crosses itself). Closed: the first point is not repeated.
std::vector<Vec3> figure_eight_centerline(double size, double lift, int n);

} // namespace ffit
