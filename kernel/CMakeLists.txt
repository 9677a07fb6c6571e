ffit_library(kernel
  SOURCES src/types.cpp src/pose.cpp src/io.cpp src/roi.cpp src/mesh_check.cpp src/numeric.cpp src/parallel.cpp src/stop.cpp
  DEPENDS CGAL::CGAL Eigen3::Eigen)
# TBB for the parallel loops (parallel.h); only parallel.cpp includes it
find_package(TBB REQUIRED)
target_link_libraries(ffit_kernel PRIVATE TBB::tbb)
