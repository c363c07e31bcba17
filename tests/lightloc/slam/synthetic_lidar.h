// A small analytic world (ground plane, box buildings, vertical poles) and a spinning-LiDAR model
// that ray-casts it exactly, so odometry tests have ground truth without any data files.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace lightloc::test {

struct Box {
  Eigen::Vector3d min, max;
};

struct Pole {
  Eigen::Vector2d centre;
  double radius = 0.2;
  double height = 5.0;
};

struct SyntheticWorld {
  std::vector<Box> boxes;
  std::vector<Pole> poles;  // The ground is the plane z = 0.
};

// Buildings on both sides of a street along +x (from x_begin to x_end) plus scattered poles.
SyntheticWorld makeStreetWorld(double x_begin, double x_end, std::uint64_t seed);

struct LidarModel {
  int beams = 64;
  int azimuth_steps = 512;
  double min_elevation_deg = -25.0;
  double max_elevation_deg = 15.0;
  double max_range = 80.0;
  double range_noise = 0.01;  // Std. dev. [m] of the range noise.
};

// Points (sensor frame) where the LiDAR at `sensor_pose` (sensor-to-world) sees the world; rays
// that hit nothing within max_range give no point.
std::vector<Eigen::Vector3f> castScan(const SyntheticWorld& world, const Eigen::Isometry3d& sensor_pose,
                                      const LidarModel& lidar, std::uint64_t seed);

// A gently weaving drive along +x at `step` metres per frame, sensor 1.8 m above the ground,
// with small roll and pitch wobble.
std::vector<Eigen::Isometry3d> weavingDrive(int frames, double step);

}  // namespace lightloc::test
