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

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
find_package(CGAL 5.5 REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

if(FFIT_SANITIZE)
  add_compile_options(-O1 -g -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(FFIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "FFIT_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
  endif()
  add_compile_options(-O2 -g -fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

# One library per folder, dependencies one way: kernel <- templates <- distance <- fitting <- extend.
function(ffit_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPENDS" ${ARGN})
  add_library(ffit_${name} ${ARG_SOURCES})
  add_library(ffit::${name} ALIAS ffit_${name})
  set_target_properties(ffit_${name} PROPERTIES EXPORT_NAME ${name} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(ffit_${name} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(ffit_${name} PUBLIC ${ARG_DEPENDS})
  target_compile_options(ffit_${name} PRIVATE -Wall -Wextra)
  install(TARGETS ffit_${name} EXPORT ffitTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

add_subdirectory(kernel)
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
