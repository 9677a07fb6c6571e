ffit_library(distance SOURCES src/distance.cpp DEPENDS ffit_templates)
