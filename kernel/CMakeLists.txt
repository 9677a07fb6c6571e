ffit_library(kernel
  SOURCES src/types.cpp src/pose.cpp src/bfgs.cpp src/io.cpp src/input.cpp src/output.cpp src/read_xyz.cpp src/read_ply.cpp src/read_off.cpp src/read_obj.cpp src/read_stl.cpp src/roi.cpp src/frame.cpp src/mesh_check.cpp src/numeric.cpp src/large_buffer.cpp src/parallel.cpp src/stop.cpp
  DEPENDS CGAL::CGAL Eigen3::Eigen)
# TBB for the parallel loops (parallel.h); only parallel.cpp includes it
find_package(TBB REQUIRED)
target_link_libraries(ffit_kernel PRIVATE TBB::tbb)
