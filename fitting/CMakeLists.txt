ffit_library(fitting SOURCES src/fit.cpp DEPENDS ffit_distance)
