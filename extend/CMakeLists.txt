ffit_library(extend SOURCES src/bspline.cpp src/extendable.cpp src/track.cpp src/tree.cpp ${PROJECT_SOURCE_DIR}/templates/src/tube_track.cpp ${PROJECT_SOURCE_DIR}/templates/src/ridge_track.cpp src/sweep.cpp src/plot.cpp src/path.cpp src/deform.cpp src/report.cpp src/detect.cpp DEPENDS ffit_fitting)
# nlohmann-json (header only) for the reports (src/report.cpp alone); no public header includes it,
# so the installed package needs it not
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(ffit_extend PRIVATE $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
