# libFuzzer targets (FFIT_FUZZ=ON, clang): one per entry point of entries.h. The library is built
# with -fsanitize=fuzzer-no-link,address,undefined (top-level CMakeLists.txt); tests/fuzz/run
# builds them, seeds a corpus from data/ and runs each for a bounded time.
find_package(nlohmann_json 3 REQUIRED)
add_library(ffit_fuzz_entries STATIC entries.cpp)
target_link_libraries(ffit_fuzz_entries PUBLIC ffit::ffit nlohmann_json::nlohmann_json)
ffit_precompile(ffit_fuzz_entries)
foreach(target xyz ply off obj stl report region)
  add_executable(fuzz_${target} fuzz_main.cpp)
  target_compile_definitions(fuzz_${target} PRIVATE FFIT_FUZZ_TARGET="${target}")
  target_link_libraries(fuzz_${target} PRIVATE ffit_fuzz_entries)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
