lightloc_add_test(lightloc_localize_test
  SOURCES
    correspondence_fixture.cpp
    svg_checks.cpp
    rigid_fit_test.cpp
    solver_robustness_test.cpp
    sc2pcr_test.cpp
    ransac_test.cpp
    metrics_test.cpp
    metrics_accumulator_test.cpp
    svg_plot_test.cpp
    eval_plots_test.cpp
    baselines_test.cpp
    oracle_test.cpp
    point_map_test.cpp
    pose_refinement_test.cpp
    map_pose_search_test.cpp
    sequence_fusion_test.cpp
  LIBS lightloc_localize)
# The Localizer and the sequence runner on a small random-weight model (lavapipe).
lightloc_add_test(lightloc_localizer_tests
  SOURCES localizer_test.cpp localizer_oracle_test.cpp synthetic_scan.cpp memory_pose_search_test.cpp
  LIBS lightloc_localize
  GPU)
