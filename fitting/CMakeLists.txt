ffit_library(fitting SOURCES src/region.cpp src/objective.cpp src/fit.cpp src/evidence.cpp src/recognize.cpp src/explained.cpp DEPENDS ffit_distance)
