// Analytic ray casting of a street world for the odometry tests.
#include "tests/lightloc/slam/synthetic_lidar.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

namespace lightloc::test {
namespace {

constexpr double kMiss = std::numeric_limits<double>::infinity();

// Slab test: distance along the unit ray to the box surface, or kMiss.
double hitBox(const Box& box, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double t_near = 0.0, t_far = kMiss;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < box.min[a] || o[a] > box.max[a]) return kMiss;
      continue;
    }
    double t0 = (box.min[a] - o[a]) / d[a], t1 = (box.max[a] - o[a]) / d[a];
    if (t0 > t1) std::swap(t0, t1);
    t_near = std::max(t_near, t0);
    t_far = std::min(t_far, t1);
    if (t_near > t_far) return kMiss;
  }
  return t_near > 0.0 ? t_near : kMiss;
}

// Side of a vertical cylinder standing on the ground (the top cap is never seen from 1.8 m).
double hitPole(const Pole& pole, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  const Eigen::Vector2d oc = o.head<2>() - pole.centre;
  const Eigen::Vector2d dxy = d.head<2>();
  const double a = dxy.squaredNorm();
  if (a < 1e-12) return kMiss;
  const double b = oc.dot(dxy), c = oc.squaredNorm() - pole.radius * pole.radius;
  const double disc = b * b - a * c;
  if (disc < 0.0) return kMiss;
  const double t = (-b - std::sqrt(disc)) / a;
  if (t <= 0.0) return kMiss;
  const double z = o.z() + t * d.z();
  return (z >= 0.0 && z <= pole.height) ? t : kMiss;
}

}  // namespace

SyntheticWorld makeStreetWorld(double x_begin, double x_end, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  SyntheticWorld world;
  for (int side : {-1, 1}) {
    double x = x_begin;
    while (x < x_end) {
      const double length = 6.0 + 14.0 * unit(rng);
      const double setback = 9.0 + 6.0 * unit(rng);
      const double depth = 8.0 + 8.0 * unit(rng);
      const double height = 4.0 + 12.0 * unit(rng);
      const double y_near = side * setback, y_far = side * (setback + depth);
      world.boxes.push_back({{x, std::min(y_near, y_far), 0.0}, {x + length, std::max(y_near, y_far), height}});
      x += length + 2.0 + 6.0 * unit(rng);  // Gaps between buildings give the along-street constraint.
    }
  }
  for (double x = x_begin; x < x_end; x += 4.0 + 6.0 * unit(rng)) {
    const double y = (unit(rng) < 0.5 ? -1.0 : 1.0) * (5.5 + 2.5 * unit(rng));
    world.poles.push_back({{x, y}, 0.15 + 0.25 * unit(rng), 3.0 + 5.0 * unit(rng)});
  }
  return world;
}

std::vector<Eigen::Vector3f> castScan(const SyntheticWorld& world, const Eigen::Isometry3d& sensor_pose,
                                      const LidarModel& lidar, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, lidar.range_noise);
  const Eigen::Vector3d origin = sensor_pose.translation();
  const double deg = std::numbers::pi / 180.0;
  std::vector<Eigen::Vector3f> points;
  points.reserve(static_cast<std::size_t>(lidar.beams) * lidar.azimuth_steps);
  for (int b = 0; b < lidar.beams; ++b) {
    const double elevation =
        (lidar.min_elevation_deg + (lidar.max_elevation_deg - lidar.min_elevation_deg) * b / (lidar.beams - 1)) * deg;
    for (int a = 0; a < lidar.azimuth_steps; ++a) {
      const double azimuth = 2.0 * std::numbers::pi * a / lidar.azimuth_steps;
      const Eigen::Vector3d local(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                  std::sin(elevation));
      const Eigen::Vector3d d = sensor_pose.linear() * local;
      double t = d.z() < -1e-9 ? -origin.z() / d.z() : kMiss;
      for (const Box& box : world.boxes) t = std::min(t, hitBox(box, origin, d));
      for (const Pole& pole : world.poles) t = std::min(t, hitPole(pole, origin, d));
      if (t > lidar.max_range) continue;
      points.push_back(((t + noise(rng)) * local).cast<float>());
    }
  }
  return points;
}

std::vector<Eigen::Isometry3d> weavingDrive(int frames, double step) {
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < frames; ++i) {
    const double x = i * step;
    const double y = 2.0 * std::sin(x / 15.0);
    const double yaw = std::atan(2.0 / 15.0 * std::cos(x / 15.0));
    const double roll = 0.01 * std::sin(0.7 * i), pitch = 0.01 * std::cos(0.5 * i);
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    pose.translation() = Eigen::Vector3d(x, y, 1.8);
    poses.push_back(pose);
  }
  return poses;
}

}  // namespace lightloc::test
