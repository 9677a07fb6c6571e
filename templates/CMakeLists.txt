ffit_library(templates SOURCES src/templates.cpp src/shapes.cpp DEPENDS ffit_kernel)
