// A structured test scene for the map-based pose tests (refinement, map search): ground, two walls
// at right angles and three boxes, no symmetry that a turned pose could fit; scans of it and pose
// helpers.
#pragma once

#include "lightloc/model/scene_map.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>
#include <random>
#include <vector>

namespace lightloc::localize::testing_scene {

// Surfaces sampled every `step` metres: ground, two walls at right angles, three boxes.
inline Eigen::Matrix3Xd structuredScene(double step) {
  std::vector<Eigen::Vector3d> p;
  for (double x = -30; x <= 30; x += step)
    for (double y = -30; y <= 30; y += step) p.emplace_back(x, y, 0.0);
  for (double s = -30; s <= 30; s += step)
    for (double z = 0; z <= 5; z += step) {
      p.emplace_back(-20.0, s, z);
      p.emplace_back(s, 25.0, z);
    }
  for (const Eigen::Vector2d& c : {Eigen::Vector2d(5, 5), Eigen::Vector2d(-8, -10), Eigen::Vector2d(12, -6)})
    for (double a = -1; a <= 1; a += step)
      for (double z = 0; z <= 2; z += step) {
        p.emplace_back(c.x() + a, c.y() - 1, z);
        p.emplace_back(c.x() + a, c.y() + 1, z);
        p.emplace_back(c.x() - 1, c.y() + a, z);
        p.emplace_back(c.x() + 1, c.y() + a, z);
      }
  Eigen::Matrix3Xd out(3, static_cast<Eigen::Index>(p.size()));
  for (size_t i = 0; i < p.size(); ++i) out.col(static_cast<Eigen::Index>(i)) = p[i];
  return out;
}

inline Eigen::Isometry3d pose(double x, double y, double z, double yaw_deg, double roll_deg = 0.0) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(roll_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(x, y, z);
  return t;
}

// The scene points within `range` of the sensor, in the sensor frame, every other one, with noise.
inline std::vector<float> scanOf(const Eigen::Matrix3Xd& scene, const Eigen::Isometry3d& sensor_to_world,
                                 double range) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.01);
  const Eigen::Isometry3d world_to_sensor = sensor_to_world.inverse();
  std::vector<float> xyz;
  for (Eigen::Index i = 0; i < scene.cols(); i += 2) {
    if ((scene.col(i) - sensor_to_world.translation()).norm() > range) continue;
    const Eigen::Vector3d q = world_to_sensor * Eigen::Vector3d(scene.col(i));
    for (int k = 0; k < 3; ++k) xyz.push_back(static_cast<float>(q[k] + noise(rng)));
  }
  return xyz;
}

inline double angleDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle() * 180 / M_PI;
}

// The scene map of `scene` at 0.25 m cells, as training would store it.
inline model::SceneMap mapOf(const Eigen::Matrix3Xd& scene) {
  model::SceneMapBuilder builder(0.25);
  builder.add(scene);
  return builder.finish();
}

// The points of `scene` above the ground (walls and boxes): on the flat ground any heading fits.
inline Eigen::Matrix3Xd aboveGround(const Eigen::Matrix3Xd& scene) {
  std::vector<Eigen::Index> kept;
  for (Eigen::Index i = 0; i < scene.cols(); ++i)
    if (scene(2, i) > 0.05) kept.push_back(i);
  return scene(Eigen::all, kept);
}

}  // namespace lightloc::localize::testing_scene
