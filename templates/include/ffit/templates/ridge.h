/// \file
/// The ridge of docs/templates.md: `z = h phi(y / w)` across its whole patch (a groove where h <
/// 0). Its kind is in ridge.cpp with it; generic code finds it in the registry (`kind.h`).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ffit/templates/templates.h"

namespace ffit {

/// ridge: `z(x, y) = height * phi(y / half_width)` across the whole patch.
struct RidgeParams {
  Pose pose;             ///< a point on the crest line's base, normal, axis (ridge direction)
  double height = 1;     ///< h, signed (h < 0 is a groove), data units
  double half_width = 1; ///< w, half the width of the ridge's foot (> 0)
};

/// A ridge on its patch (docs/templates.md).
class RidgeTemplate final : public FeatureTemplate {
 public:
  RidgeParams params; ///< its parameters
  Patch patch;        ///< the patch it covers

  RidgeTemplate() = default;
  /// A ridge of these parameters on this patch.
  RidgeTemplate(const RidgeParams& p, const Patch& patch) : params(p), patch(patch) {}
  TemplateType type() const override { return TemplateType::ridge; }
  const Patch* base_patch() const override { return &patch; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  Pose pose() const override { return params.pose; }
  Layout layout(int n) const override;
  Vec3 point(const Sample& sample) const override;
  Vec3 point(const Sample& sample, Eigen::Matrix3Xd& jacobian) const override;
  void points(const std::vector<Sample>& samples, std::vector<Vec3>& points, Eigen::MatrixXd& jacobians) const override;
  void points(const std::vector<Sample>& samples, std::vector<Vec3>& points) const override;
  void surface_distances(const std::vector<Vec3>& points, Eigen::VectorXd& d, Eigen::MatrixXd* jacobian) const override;
  std::unique_ptr<FeatureTemplate> clone() const override { return std::make_unique<RidgeTemplate>(*this); }
  std::any typed_parameters() const override { return params; }
};

} // namespace ffit
