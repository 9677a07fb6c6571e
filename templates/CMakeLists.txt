ffit_library(templates
  SOURCES src/templates.cpp src/registry.cpp src/starts.cpp src/bump.cpp src/ridge.cpp src/hole.cpp src/tube.cpp src/step.cpp src/shapes.cpp
  DEPENDS ffit_kernel)
