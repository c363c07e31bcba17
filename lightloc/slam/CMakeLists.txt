# lightloc_slam: the SCG + odometry fusion (Kalman filter) and the built-in LiDAR odometry.
set(LIGHTLOC_SLAM_SOURCES
  icp_odometry.cpp
  icp_registration.cpp
  kalman_fusion.cpp
  trajectory_tools.cpp
  voxel_hash_map.cpp
)
add_library(lightloc_slam STATIC ${LIGHTLOC_SLAM_SOURCES})
target_link_libraries(lightloc_slam PUBLIC lightloc_base)
target_link_libraries(lightloc INTERFACE lightloc_slam)
