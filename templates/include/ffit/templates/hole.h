/// \file
/// The hole of docs/templates.md: its base with an elliptic hole, its wall and chamfer (`T^I`), and
/// the hole's disk (`T^O`). Its kind is in hole.cpp with it; generic code finds it in the registry
/// (`kind.h`).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ffit/templates/templates.h"

namespace ffit {

/// hole: the base plane with the elliptical hole `(x/radius_u)^2 + (y/radius_v)^2 < 1`, `T^I`
/// the patch minus the hole plus a wall of `depth` along `-normal` (its top `chamfer` inset at 45
/// degrees), `T^O` the hole's disk.
struct HoleParams {
  Pose pose;           ///< hole center on the base plane, normal, axis (long semi-axis)
  double radius_u = 1; ///< a (> 0)
  double radius_v = 1; ///< b (> 0; a >= b by convention)
  double depth = 0;    ///< d >= 0: the wall's depth below the base plane (0 for a sheet)
  double chamfer = 0;  ///< c >= 0: the wall's first c of depth runs in at 45 degrees (docs/templates.md)
};

/// A hole on its patch (docs/templates.md).
class HoleTemplate final : public PatchTemplate<HoleTemplate, HoleParams> {
 public:
  using PatchTemplate::PatchTemplate;
  TemplateType type() const override { return TemplateType::hole; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  /// The ring between the hole's rim and the patch boundary (4(n-1) directions, n rings), the
  /// wall (n rows, only when depth > 0) and the disk `T^O`.
  Layout layout(int n) const override;
};

extern template class PatchTemplate<HoleTemplate, HoleParams>;

/// Puts a hole into its canonical form, as a bump (bump.h).
void canonicalize(HoleParams& params);

} // namespace ffit
