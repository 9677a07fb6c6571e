find_package(Catch2 2 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_executable(ffit_tests main.cpp test_kernel.cpp test_templates.cpp test_distance.cpp test_fitting.cpp test_fit.cpp test_extend.cpp
  test_deform.cpp test_robustness.cpp test_inputs.cpp test_engines.cpp test_trust.cpp test_bases.cpp test_parts.cpp test_sections.cpp test_trees.cpp test_control.cpp test_cgal.cpp test_density.cpp test_told.cpp test_phantoms.cpp test_kinds.cpp test_regions.cpp test_detect.cpp fuzz/entries.cpp)
target_link_libraries(ffit_tests PRIVATE ffit::ffit Catch2::Catch2 nlohmann_json::nlohmann_json)
ffit_precompile(ffit_tests)
target_compile_definitions(ffit_tests PRIVATE FFIT_DATA_DIR="${PROJECT_SOURCE_DIR}/data" FFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The generated fitting suite is the slow part: its own test, so that ctest -j2 runs it beside the rest.
# (tracking apart from the rest, so that ctest -j2 runs them side by side: under the sanitizers
# each is long). A spec of exclusions alone would also run the hidden experiments: "~[.]" keeps
# them out.
add_test(NAME unit COMMAND ffit_tests "~[.]~[suite]~[trust]~[extend]~[regions]~[detect]")
add_test(NAME extend COMMAND ffit_tests "[extend]")
add_test(NAME fitting-suite COMMAND ffit_tests "[suite]")
# Decisions over noise levels, sizes and turns, and the standard errors' coverage by simulation.
add_test(NAME trust COMMAND ffit_tests "[trust]")
# One feature's recognition in regions drawn by a rule (spheres and boxes of several sizes, shifted).
add_test(NAME regions COMMAND ffit_tests "[regions]")
# Every feature of a whole scan (generated plates of several features, a featureless panel).
add_test(NAME detect COMMAND ffit_tests "[detect]")
if(FFIT_BUILD_APPS)
  add_test(NAME cli COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:ffit_cli> ${PROJECT_SOURCE_DIR}/data)
endif()
# Under the sanitizers (thirty times slower) a fast subset that still takes every code path: every
# sixteenth case of trust's and every thirty-second of the fitting suite's and the regions' (every eighth of the
# real cube's 36 boxes, of the real parts' 47 regions and of the 32 chamfered holes in unit; the suite holds the curved bases' shapes, each a base and a
# second fit a type), and the CLI's checks
# without the runs repeated for a comparison and the long ones whose code a shorter one takes too
# (FFIT_CLI_QUICK, see cli_test.sh); all of them, and the coverage's statistics, run in Release.
# The longest first, so that ctest -j2 keeps both cores busy to the end: unit on one, cli and then
# extend on the other.
if(FFIT_SANITIZE)
  set_tests_properties(trust PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=16")
  set_tests_properties(fitting-suite PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=32")
  set_tests_properties(regions PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=32")
  set_tests_properties(detect PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=10")
  if(FFIT_BUILD_APPS)
    set_tests_properties(cli PROPERTIES ENVIRONMENT "FFIT_CLI_QUICK=1" COST 80)
  endif()
  set_tests_properties(unit PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=8" COST 100)
  # the tube sections' and trees' generated suites ([section]: 18 elliptic tubes, 6 lofts;
  # [tree]: 30 junctions, 14 starts on a three-level tree), every eighth (their noise levels in
  # turn; the whole of them runs under FFIT_SUITE_EVERY=1)
  set_tests_properties(extend PROPERTIES ENVIRONMENT "FFIT_SUITE_EVERY=8" COST 60)
endif()
