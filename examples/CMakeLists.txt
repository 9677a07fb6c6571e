# ffit's examples: short programs, one scenario each, built against an installed ffit
# (find_package(ffit)) as an application would be; CI builds them against its install and runs
# each (`run_examples`, below, with the bundled data).
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build-examples
#   build-examples/recognize_point_set data/cgal/cube.pwn
cmake_minimum_required(VERSION 3.16)
project(ffit_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(ffit 0.1 REQUIRED)
foreach(example recognize_point_set recognize_surface_mesh track_and_sweep deform_in_place)
  add_executable(${example} ${example}.cpp)
  target_link_libraries(${example} PRIVATE ffit::ffit)
  target_compile_options(${example} PRIVATE -Wall -Wextra -Wpedantic)
endforeach()
