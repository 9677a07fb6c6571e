/// \file
/// A fitted template's parameters as their own type, without casts or names: the struct of its
/// type (its class's `params`), held in a `FeatureParameters` and taken out with `get_if` or `get`.
/// The holder is open: each template class hands out its own struct
/// (`FeatureTemplate::typed_parameters`), so a type added later needs no edit here.
#pragma once

#include <any>
#include <string>

#include "ffit/kernel/error.h"
#include "ffit/templates/templates.h"

namespace ffit {

/// The parameters of a template of any type: its type's struct.
class FeatureParameters {
 public:
  FeatureParameters() = default;
  /// The parameters `params` (a type's struct) of a template named `name`.
  FeatureParameters(std::any params, std::string name) : params_(std::move(params)), name_(std::move(name)) {}
  /// The struct, if it is a `P` (none for another type's).
  template <class P>
  const P* get_if() const {
    return std::any_cast<P>(&params_);
  }
  /// The type's name ("bump", ...), or "" for none.
  const std::string& name() const { return name_; }
  /// Whether it holds a struct.
  bool has_value() const { return params_.has_value(); }

 private:
  std::any params_;
  std::string name_;
};

/// The struct of `parameters` if it is a `P` (`get_if<P>(&p)`, as `std::get_if`), else null.
template <class P>
const P* get_if(const FeatureParameters* parameters) {
  return parameters ? parameters->get_if<P>() : nullptr;
}

/// The struct of `parameters`, which must be a `P`.
/// \throw InvalidArgument naming the type it holds where it is another.
template <class P>
const P& get(const FeatureParameters& parameters) {
  if (const P* p = parameters.get_if<P>()) return *p;
  throw InvalidArgument("the parameters are a " +
                        (parameters.name().empty() ? std::string("template of no type") : parameters.name()) +
                        "'s, not of the type asked for");
}

/// The template's parameters as its type's struct (its class's `params`).
/// \throw InvalidArgument for a template whose class hands out no struct.
FeatureParameters typed_parameters(const FeatureTemplate& t);

} // namespace ffit
