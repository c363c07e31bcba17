# lightloc_localize: pose solvers on 3-D correspondences (SC2-PCR, RANSAC), localization metrics
# and evaluation plots (CPU only, Eigen), plus the Localizer that runs a LightLoc model on scans
# and the sequence-level localization and evaluation the CLI uses (these need lightloc_model and
# lightloc_data), and the localize-and-fuse pipeline (sequence_fusion: needs lightloc_slam, a leaf
# that depends on Eigen only).
add_library(lightloc_localize STATIC
  rigid_fit.cpp
  pose_estimate.cpp
  ransac.cpp
  sc2pcr.cpp
  pose_solver.cpp
  metrics.cpp
  metrics_accumulator.cpp
  svg_plot.cpp
  eval_plots.cpp
  localizer.cpp
  trajectory_output.cpp
  sequence_localization.cpp
  evaluation_report.cpp
  oracle.cpp
  baselines.cpp
  point_map.cpp
  pose_refinement.cpp
  map_pose_search.cpp
  memory_pose_search.cpp
  sequence_fusion.cpp)
target_link_libraries(lightloc_localize PUBLIC lightloc_model lightloc_data lightloc_slam lightloc_headers)
target_link_libraries(lightloc INTERFACE lightloc_localize)
