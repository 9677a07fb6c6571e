// What the automatic starts of the height-field types (bump, ridge, step) share (internal to
// templates/): the points' heights above the region's base plane, the feature's side, and the
// weighted moments of the points on that side; and the bounds every type's start keeps to.
#pragma once

#include <functional>
#include <vector>

#include "ffit/templates/region.h"

namespace ffit::starts {

// The thresholds the types' starts share (docs/how-it-works.md, "Starts' thresholds"). Each is a
// property of the templates' profile or of a sampling, not of a scan, so none is an option.

// The second moment of the profile's weights (1 - rho^2)^3 over an ellipse of radius a along an
// axis is a^2 / 10: a footprint's radius is the root of 10 times its points' variance.
constexpr double kEllipseMoment = 10;
// The same across a band of half-width w, (1 - t^2)^3 over |t| < 1: w^2 / 9.
constexpr double kBandMoment = 9;
// The narrowest start, in point spacings: a narrower feature holds a point or two across it, too
// few for its width to be measured.
constexpr double kMinWidthSpacings = 3;
// The widest start, as a share of its map's bound (half the patch's smaller side, ParameterMap):
// inside it the logistic map still has a slope; at the bound it has none, and the fit could not
// move the start.
constexpr double kMaxExtentShare = 0.9;
// The lowest start height, in noise levels (of the feature's sign): at a height near 0 the surface
// is its base whatever its extents and center, and the fit has no gradient in them; three noise
// levels is as low as a feature the data shows stands.
constexpr double kMinHeightNoise = 3;

struct Moments {
  Vec3 center = Vec3::Zero(); // in the base plane, world-local coordinates
  Vec3 major = Vec3::UnitX();
  double var_major = 0, var_minor = 0;
};

// Weighted centroid and second moments of in-plane positions.
Moments plane_moments(const Region& region, const std::vector<double>& w);

// Heights of the points above the base plane.
std::vector<double> heights(const Region& region);

// Heights smoothed over each point's neighbourhood in the base plane (the median of a window
// eight spacings wide, some fifteen points), and the noise of each (1.25 times the noise over
// the root of its count): a feature three noise levels tall stands out of its medians' noise by
// about ten. (On raw heights, the side of a bump three noise levels tall was a coin's toss, and
// its start 1.6 times too wide.)
struct Smoothed {
  std::vector<double> z, sd;
};
Smoothed smoothed_heights(const Region& region, const std::vector<double>& z);

// The sign of the feature (+1 up, -1 down), from the smoothed heights beyond three of their
// noise levels. (A start smooths once, `smoothed_heights`, for this and its footprint.)
int feature_sign(const Region& region, const Smoothed& smoothed);

// Weights for moments: the smoothed height above three of its noise levels on the feature's side
// (the excess, so that noise points just over the threshold, all over the patch, weigh little).
std::vector<double> feature_weights(const Region& region, const Smoothed& smoothed, int sign);

// The moments of the feature's footprint. Noise points just above the threshold far from the
// feature inflate the moments of a low feature (a bump 9 noise levels high started 2.2 times
// too wide and stalled there): two passes keep only the points within 1.5 times the footprint
// the moments found (`band`: across the major axis only, for a feature that runs across the patch).
Moments footprint(const Region& region, const Smoothed& smoothed, int sign, bool band);

// The least-squares height for a given footprint and profile: h = sum z phi / sum phi^2, with
// phi = `profile_at(l)` at each point's local coordinates l in `pose`; at least three noise
// levels, of the feature's sign.
double fit_height(const Pose& pose, const Region& region, const std::vector<double>& z, int sign,
                  const std::function<double(const Vec3&)>& profile_at);

// The region's base plane, or the plane holding the most points within `band` of it where that is
// a flat of the region's whole extent: half as many points again as the base plane's band, over
// 60% of the patch both ways, within 30 degrees of the base plane (starts.cpp). Where a hole's
// wall holds most of a region, the base plane, robust against a minority, lies across it; the
// flat about it is the hole's plate.
Pose flat_plane(const Region& region, double band);

} // namespace ffit::starts
