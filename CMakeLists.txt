cmake_minimum_required(VERSION 3.16)
project(ffit VERSION 0.1.0 DESCRIPTION "Freeform feature templates fitted to 3-D scans" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FFIT_BUILD_TESTS "Build the Catch2 tests" ON)
option(FFIT_BUILD_BENCHMARKS "Build the benchmark programs" OFF)
option(FFIT_BUILD_APPS "Build the ffit command-line tool" ON)
option(FFIT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(FFIT_WITH_EMBREE "Build the optional Embree 3 distance back end (libembree-dev)" OFF)
option(FFIT_FUZZ "Build the libFuzzer targets (clang; the library instrumented, with ASan and UBSan)" OFF)
option(FFIT_PCH "Precompile the CGAL and Eigen headers that every source includes, once a target (faster builds)" ON)

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL 5.5 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

if(FFIT_SANITIZE)
  # line tables only (-g1): the reports' stacks keep their files and lines; full debug information
  # took a third of the sanitizer build's time and tripled its objects
  add_compile_options(-O1 -g1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FFIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FFIT_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-O2 -g1 -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# The headers every source of ffit includes through ffit/kernel/types.h take most of the build's
# time, and nearly every source includes them. They are precompiled once, with the kernel
# library, and every other target reuses that header (a precompiled header serves only the flags it was built with: hence
# position-independent code everywhere, -fPIC in the programs too, where CMake would say -fPIE).
# The sources still include what they use; a build with FFIT_PCH=OFF is the check that they do.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
function(ffit_precompile target)
  if(NOT FFIT_PCH)
  elseif(target STREQUAL "ffit_kernel")
    target_precompile_headers(${target} PRIVATE <CGAL/Exact_predicates_inexact_constructions_kernel.h>
      <CGAL/Surface_mesh.h> <Eigen/Core> <Eigen/Geometry> <algorithm> <cmath> <string> <vector>)
  else()
    target_precompile_headers(${target} REUSE_FROM ffit_kernel)
    get_target_property(type ${target} TYPE)
    if(type STREQUAL "EXECUTABLE")
      set_target_properties(${target} PROPERTIES POSITION_INDEPENDENT_CODE OFF)
      target_compile_options(${target} PRIVATE -fPIC)
    endif()
  endif()
endfunction()

# One library per folder, dependencies one way: kernel <- templates <- distance <- fitting <- extend.
function(ffit_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS" ${ARGN})
  add_library(ffit_${name} ${ARG_SOURCES})
  add_library(ffit::${name} ALIAS ffit_${name})
  # (DEBUG_POSTFIX: a Debug and a Release build install side by side into one prefix, each
  # configuration's targets file naming its own libraries)
  set_target_properties(ffit_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON DEBUG_POSTFIX d)
  target_include_directories(ffit_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(ffit_${name} PUBLIC ${ARG_DEPENDS})
  target_compile_options(ffit_${name} PRIVATE -Wall -Wextra)
  ffit_precompile(ffit_${name})
  install(TARGETS ffit_${name} EXPORT ffitTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# ffit/version.h, from the project's version: in the build tree beside the kernel's headers, and
# installed with them
configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/include/ffit/version.h @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/include/ffit/version.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/ffit)

add_subdirectory(kernel)
target_include_directories(ffit_kernel PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)
add_subdirectory(templates)
add_subdirectory(distance)
add_subdirectory(fitting)
add_subdirectory(extend)

# The aggregate that applications link: ffit::ffit.
add_library(ffit INTERFACE)
add_library(ffit::ffit ALIAS ffit)
target_link_libraries(ffit INTERFACE ffit_kernel ffit_templates ffit_distance ffit_fitting ffit_extend)
install(TARGETS ffit EXPORT ffitTargets)

install(EXPORT ffitTargets NAMESPACE ffit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ffit)
configure_package_config_file(cmake/ffitConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/ffitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ffit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/ffitConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/ffitConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/ffitConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/ffit)

install(FILES LICENSE DESTINATION ${CMAKE_INSTALL_DOCDIR} RENAME copyright)
# the README beside its docs/ pages, as in the repository, so that its links hold there too
install(FILES README.md CHANGELOG.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(FILES docs/manual.md docs/cli.md docs/library.md docs/templates.md docs/how-it-works.md docs/accuracy.md
  docs/reliability.md docs/limitations.md docs/architecture.md docs/detect.md DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs)
# the examples, one scenario each, with the CMake project that builds them against the package
install(DIRECTORY examples/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
# the HTML reference, where Doxygen made it (`doxygen tools/Doxyfile` writes build/doxygen/html in the
# source tree; FFIT_DOXYGEN_HTML_DIR names another place)
set(FFIT_DOXYGEN_HTML_DIR "${PROJECT_SOURCE_DIR}/build/doxygen/html" CACHE PATH "the HTML reference to install")
install(DIRECTORY ${FFIT_DOXYGEN_HTML_DIR}/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/html OPTIONAL)

if(FFIT_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(FFIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FFIT_BUILD_BENCHMARKS)
  add_subdirectory(benchmarks)
endif()
if(FFIT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# `cpack` (in the build directory) makes a Debian package of what `cmake --install` installs: the
# libraries, the headers, the CMake package, the tool and the docs, under /usr. Its dependencies
# are the Debian packages that the headers and the CMake package need (CGAL's, Eigen's and TBB's
# development packages, GMP and MPFR) and the tool's Boost.Program_options (CI installs the package
# on the machine and builds tests/consumer against it).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ffit)
set(CPACK_PACKAGE_VENDOR "the ffit authors")
set(CPACK_PACKAGE_CONTACT "the ffit authors <ffit@invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION "ffit fits parameterized freeform feature templates (bump, ridge, hole, step, tube) to unstructured 3-D scans, recognizes each feature's type, tracks tubes and ridges, and edits scans through the fitted parameters: a C++17 library on CGAL and Eigen (find_package(ffit)) and the ffit command-line tool.")
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_RESOURCE_FILE_LICENSE ${PROJECT_SOURCE_DIR}/LICENSE)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "libcgal-dev (>= 5.5), libeigen3-dev (>= 3.3), libtbb-dev, libgmp-dev, libmpfr-dev, libboost-program-options-dev")
if(FFIT_WITH_EMBREE)
  string(APPEND CPACK_DEBIAN_PACKAGE_DEPENDS ", libembree-dev")
endif()
include(CPack)
