ffit_library(extend SOURCES src/bspline.cpp src/track.cpp src/sweep.cpp src/plot.cpp DEPENDS ffit_fitting)
