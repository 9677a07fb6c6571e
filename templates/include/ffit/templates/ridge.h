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
class RidgeTemplate final : public PatchTemplate<RidgeTemplate, RidgeParams> {
 public:
  using PatchTemplate::PatchTemplate;
  TemplateType type() const override { return TemplateType::ridge; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  Layout layout(int n) const override;
};

extern template class PatchTemplate<RidgeTemplate, RidgeParams>;

} // namespace ffit
