ffit_library(fitting SOURCES src/bfgs.cpp DEPENDS ffit_distance)
