// The fuzzed entry points: each takes arbitrary bytes and must return normally. A sanitizer
// report, a crash, a hang, an exception other than ffit's InvalidInput/InvalidArgument, or a
// result that breaks its invariants (checked here, abort()) is a finding. The libFuzzer targets
// (fuzz_main.cpp) and the regression test (test_robustness.cpp, inputs in regressions/) call
// the same functions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ffit::fuzz {

/// The targets by name: "xyz", "ply", "off", "obj", "stl" (read_geometry on a file with that
/// ending), "report" (deform's reader of fit reports) and "region" (region selection, set-up, a fit,
/// recognition or a track on points decoded from the bytes).
const std::vector<std::string>& targets();

/// Runs target `name` on the bytes. \pre `name` is one of `targets()`.
void run(const std::string& name, const std::uint8_t* data, std::size_t size);

} // namespace ffit::fuzz
