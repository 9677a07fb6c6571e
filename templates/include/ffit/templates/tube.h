/// \file
/// The tube of docs/templates.md, the hole made extendable: one instance is a segment of wall of an
/// elliptic section. Its kind is in tube.cpp with it; the tracks of extend/ sweep its instances.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ffit/templates/templates.h"

namespace ffit {

/// tube: one instance is the wall `o + s u + b cos(t) v + a sin(t) n`, `|s| <= length / 2`, an
/// elliptic section with semi-axes `a = radius_u` along n (the section axis) and `b = radius_v`
/// along v (a circle of radius r when a = b = r); `T^O` is the section scaled by 0.8 at `s = 0`.
struct TubeParams {
  Pose pose; ///< a point on the tube's axis; `axis` (u) is the tube's direction, `normal` (n) its section's major axis
  double radius_u = 1; ///< a (> 0): the semi-axis along n
  double radius_v = 1; ///< b (> 0; a >= b by convention): the semi-axis along v

  TubeParams() = default;
  /// A round section of radius `r`.
  TubeParams(const Pose& pose, double r) : pose(pose), radius_u(r), radius_v(r) {}
  /// An elliptic section.
  TubeParams(const Pose& pose, double a, double b) : pose(pose), radius_u(a), radius_v(b) {}
  /// The mean radius `(a + b) / 2` (the reports' `radius`).
  double radius() const { return 0.5 * (radius_u + radius_v); }
};

/// One tube instance: a cylinder segment of a track (docs/templates.md).
class TubeTemplate final : public FeatureTemplate {
 public:
  TubeParams params; ///< its parameters
  double length = 1; ///< l, the segment length (the extension step), fixed per run (> 0)

  TubeTemplate() = default;
  /// A segment of these parameters and length.
  TubeTemplate(const TubeParams& p, double length) : params(p), length(length) {}
  TemplateType type() const override { return TemplateType::tube; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  Pose pose() const override { return params.pose; }
  /// `n` axial x `n` angular samples on the wall; `T^O` has `n` angles and `n/2` rings.
  Layout layout(int n) const override;
  Vec3 point(const Sample& sample) const override;
  Vec3 point(const Sample& sample, Eigen::Matrix3Xd& jacobian) const override;
  void surface_distances(const std::vector<Vec3>& points, Eigen::VectorXd& d, Eigen::MatrixXd* jacobian) const override;
  std::unique_ptr<FeatureTemplate> clone() const override { return std::make_unique<TubeTemplate>(*this); }
  std::any typed_parameters() const override { return params; }
  void move_support(const Mat3&, const Vec3&, double s) override { length *= s; }
};

/// Puts a tube's section into its canonical form: `radius_u >= radius_v` (swapping them turns the section's axis
/// n by 90 degrees about the tube's axis), the tube's axis kept.
void canonicalize(TubeParams& params);

} // namespace ffit
