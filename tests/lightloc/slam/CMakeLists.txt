lightloc_add_test(lightloc_slam_tests
  SOURCES icp_odometry_test.cpp kalman_fusion_test.cpp trajectory_tools_test.cpp loop_trajectory.cpp
          synthetic_lidar.cpp
  LIBS lightloc_slam lightloc_train)
