// A libFuzzer target: FFIT_FUZZ_TARGET names the entry point of entries.h it feeds.
#include <cstddef>
#include <cstdint>
#include <memory>

#include "entries.h"
#include "ffit/kernel/parallel.h"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  // one thread: a finding reproduces from its input alone
  static const auto limit = std::make_unique<ffit::ThreadLimit>(1);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  ffit::fuzz::run(FFIT_FUZZ_TARGET, data, size);
  return 0;
}
