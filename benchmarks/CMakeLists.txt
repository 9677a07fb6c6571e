# Benchmarks: a small harness of our own (median and interquartile range over repeats, one
# report file), so that ratios measured in one process sit side by side.
add_executable(bench_distance bench_distance.cpp)
target_link_libraries(bench_distance PRIVATE ffit::ffit)
ffit_precompile(bench_distance)
target_compile_definitions(bench_distance PRIVATE FFIT_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}"
  FFIT_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

add_executable(bench_fit bench_fit.cpp)
target_link_libraries(bench_fit PRIVATE ffit::ffit)
ffit_precompile(bench_fit)
target_compile_definitions(bench_fit PRIVATE FFIT_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}"
  FFIT_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

add_executable(bench_extend bench_extend.cpp)
target_link_libraries(bench_extend PRIVATE ffit::ffit)
ffit_precompile(bench_extend)
target_compile_definitions(bench_extend PRIVATE FFIT_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}"
  FFIT_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")

# Raw engines side by side. nanoflann (Debian's libnanoflann-dev, header only) is optional: without
# it the report says so.
add_executable(bench_queries bench_queries.cpp brute_force.cpp)
# the vectorised brute force needs it to if-convert its selects (its file has no CGAL)
set_source_files_properties(brute_force.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math SKIP_PRECOMPILE_HEADERS ON)
target_link_libraries(bench_queries PRIVATE ffit::ffit)
ffit_precompile(bench_queries)
target_compile_definitions(bench_queries PRIVATE FFIT_CXX_FLAGS="${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_RELEASE}"
  FFIT_COMPILER="${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp)
if(NANOFLANN_INCLUDE_DIR)
  target_include_directories(bench_queries PRIVATE ${NANOFLANN_INCLUDE_DIR})
  target_compile_definitions(bench_queries PRIVATE FFIT_HAVE_NANOFLANN)
endif()
