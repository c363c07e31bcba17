# lightloc_localize: pose solvers on 3-D correspondences (SC2-PCR, RANSAC), localization metrics
# and evaluation plots. CPU only (Eigen); independent of the model so that it can be tested alone.
add_library(lightloc_localize STATIC
  atomic_file.cpp
  rigid_fit.cpp
  pose_estimate.cpp
  ransac.cpp
  sc2pcr.cpp
  pose_solver.cpp
  metrics.cpp
  metrics_accumulator.cpp
  svg_plot.cpp
  eval_plots.cpp)
target_link_libraries(lightloc_localize PUBLIC lightloc_headers)
target_link_libraries(lightloc INTERFACE lightloc_localize)
