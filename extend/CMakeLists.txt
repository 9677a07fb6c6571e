ffit_library(extend SOURCES src/bspline.cpp DEPENDS ffit_fitting)
