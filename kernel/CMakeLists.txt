ffit_library(kernel
  SOURCES src/types.cpp src/pose.cpp src/io.cpp src/roi.cpp src/mesh_check.cpp src/numeric.cpp
  DEPENDS CGAL::CGAL Eigen3::Eigen)
