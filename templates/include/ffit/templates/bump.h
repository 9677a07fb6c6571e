/// \file
/// The bump of docs/templates.md: `z = h phi(rho)` over an elliptic footprint on its base (a cavity
/// where h < 0). Its kind (start, canonical form, edits) is in bump.cpp with it; generic code finds
/// it in the registry (`kind.h`).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ffit/templates/templates.h"

namespace ffit {

/// bump: `z(x, y) = height * phi(rho)`, `rho^2 = (x/radius_u)^2 + (y/radius_v)^2`.
struct BumpParams {
  Pose pose;           ///< center on the base plane, normal, axis (long semi-axis)
  double height = 1;   ///< h, signed (h < 0 is a cavity), data units
  double radius_u = 1; ///< a, semi-axis along `axis` where the bump meets its base (> 0)
  double radius_v = 1; ///< b, semi-axis along `normal x axis` (> 0; a >= b by convention)
};

/// A bump on its patch (docs/templates.md).
class BumpTemplate final : public PatchTemplate<BumpTemplate, BumpParams> {
 public:
  using PatchTemplate::PatchTemplate;
  TemplateType type() const override { return TemplateType::bump; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  Layout layout(int n) const override;
};

extern template class PatchTemplate<BumpTemplate, BumpParams>;

/// Puts a bump or hole into its canonical form: `radius_u >= radius_v` (swapping them turns the
/// axis by 90 degrees about the normal), and the axis sign chosen so that its largest
/// component is positive.
void canonicalize(BumpParams& params);

} // namespace ffit
