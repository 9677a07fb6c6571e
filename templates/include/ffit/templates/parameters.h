/// \file
/// A fitted template's parameters as their own type, without casts or names: a
/// `std::variant` of the parameter structs of the types (`std::visit` it, or `std::get_if`).
#pragma once

#include <variant>

#include "ffit/templates/bump.h"
#include "ffit/templates/hole.h"
#include "ffit/templates/ridge.h"
#include "ffit/templates/step.h"
#include "ffit/templates/templates.h"
#include "ffit/templates/tube.h"

namespace ffit {

/// The parameters of any template type: the struct of its type.
using FeatureParameters = std::variant<BumpParams, RidgeParams, HoleParams, StepParams, TubeParams>;

/// The template's parameters as its type's struct (a bump's `BumpParams`, ...).
/// \throw InvalidArgument for a template of a type outside the variant (a type added later).
FeatureParameters typed_parameters(const FeatureTemplate& t);

} // namespace ffit
