ffit_library(extend SOURCES src/bspline.cpp src/track.cpp DEPENDS ffit_fitting)
