lightloc_add_test(lightloc_slam_tests
  SOURCES icp_odometry_test.cpp synthetic_lidar.cpp
  LIBS lightloc_slam)
