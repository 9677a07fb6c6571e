# A tiny CGAL-based application that uses the installed ffit package: CI builds it against
# `cmake --install` output (Release and Debug installed side by side, each configuration linking
# its own libraries) and against the Debian package `cpack` makes, to prove that
# find_package(ffit) with its components and ffit::ffit work.
cmake_minimum_required(VERSION 3.16)
project(ffit_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(ffit 0.1 REQUIRED COMPONENTS kernel templates distance)
add_executable(ffit_consumer main.cpp)
target_link_libraries(ffit_consumer PRIVATE ffit::distance)
