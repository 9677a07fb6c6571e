/// \file
/// The step of docs/templates.md: a smooth step of height `h` across the whole patch, rising over a
/// band of half-width `w`. Its profile is the integral of the bump's and ridge's profile, so a
/// step-up and a step-down are one type by the sign of `h`. Its kind (start, canonical form,
/// edits) is in step.cpp with it; generic code finds it in the registry (`kind.h`).
#pragma once

#include <memory>

#include "ffit/templates/templates.h"

namespace ffit {

/// step: `z(x, y) = height * S(y / half_width)`, `S` the normalized integral of the profile.
struct StepParams {
  Pose pose; ///< a point of the step's middle line on its lower base (z = 0 side), normal, axis (the step's direction)
  double height = 1;     ///< h, signed: the surface rises by h along v = normal x axis (h < 0: it falls)
  double half_width = 1; ///< w, half the width of the band over which it rises (> 0)
};

/// `S(t) = 0` for `t <= -1`, `1` for `t >= 1`, and between `1/2 + 35/32 (t - t^3 + 3 t^5 / 5 - t^7 / 7)`:
/// the integral of `phi` normalized to 1 (C3, `S(-t) = 1 - S(t)`, `S' = 35/32 phi`).
double step_profile(double t);

/// A step on its patch (docs/templates.md).
class StepTemplate final : public PatchTemplate<StepTemplate, StepParams> {
 public:
  using PatchTemplate::PatchTemplate;
  TemplateType type() const override { return TemplateType::step; }
  std::vector<std::string> parameter_names() const override;
  Eigen::VectorXd parameters() const override;
  void set_parameters(const Eigen::VectorXd& q) override;
  /// The grid graded across the band `|y| < w`, as a ridge's.
  Layout layout(int n) const override;
};

extern template class PatchTemplate<StepTemplate, StepParams>;

} // namespace ffit
