ffit_library(fitting SOURCES src/bfgs.cpp src/fit.cpp DEPENDS ffit_distance)
