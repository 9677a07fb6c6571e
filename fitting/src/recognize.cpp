// Recognition (Algorithm 1): every type fitted, the feature that is there with the smallest
// sigma chosen against a flat null hypothesis.
#include <chrono>
#include <limits>

#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "staged.h"

namespace ffit {

Recognition recognize(const Region& region, const RecognizeOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  Recognition out;
  out.plane_sigma = staged::base_plane_sigma(region);
  FitOptions fit = options.fit;
  fit.plane_margin = options.plane_margin;
  fit.void_fraction = options.void_fraction;
  const std::vector<TemplateType> types = options.types.empty() ? region_types() : options.types;
  // the types' fits are independent: side by side (each candidate in its own slot, in order)
  out.candidates.resize(types.size());
  parallel_for(types.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out.candidates[i] = fit_template(region, types[i], fit);
  }, 1);
  // the feature that is there (FitResult::found) with the smallest sigma; none when none is
  double best = std::numeric_limits<double>::infinity();
  for (const FitResult& c : out.candidates)
    if (c.found && c.sigma < best) best = c.sigma, out.type = c.type;
  out.time_s = seconds_since(t0);
  return out;
}

std::string to_string(const std::optional<TemplateType>& type) { return type ? to_string(*type) : std::string("none"); }

} // namespace ffit
