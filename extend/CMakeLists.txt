ffit_library(extend SOURCES src/bspline.cpp src/track.cpp src/sweep.cpp src/plot.cpp src/path.cpp src/deform.cpp DEPENDS ffit_fitting)
