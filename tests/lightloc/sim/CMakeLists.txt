lightloc_add_test(lightloc_sim_test
  SOURCES scene_config_test.cpp sensor_scan_test.cpp drives_test.cpp drive_passes_test.cpp sim_checks_test.cpp dataset_test.cpp
  LIBS lightloc_sim lightloc_sim_test_scene)
