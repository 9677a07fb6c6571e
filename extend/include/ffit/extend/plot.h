/// \file
/// A picture of a track's progress: per-step time and objective (the paper's Figure 7b) as SVG.
#pragma once

#include <string>

#include "ffit/extend/track.h"

namespace ffit {

/// An SVG document with two panels over the step index: the objective of each step (with the
/// gate as a dashed line) and its time in milliseconds. A track through a crossing shows it as a
/// spike in both; the start instance's time is the whole start-up (growing balls, the noise
/// estimate), so it stands out too, where the start was.
std::string steps_svg(const Track& track, const std::string& title = "");

} // namespace ffit
