ffit_library(distance SOURCES src/compare.cpp src/distance.cpp src/embree.cpp src/engine.cpp src/sampling.cpp DEPENDS ffit_templates)

# The optional Embree back end (embree.h): off by default; CGAL's AABB tree is always there.
if(FFIT_WITH_EMBREE)
  find_package(embree 3 REQUIRED)
  target_link_libraries(ffit_distance PRIVATE embree)
  set_source_files_properties(src/embree.cpp PROPERTIES COMPILE_DEFINITIONS FFIT_HAVE_EMBREE)
endif()
