// Synthetic LiDAR -> world correspondences with a known pose, noise and outliers.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>

namespace lightloc::localize::test {

struct SyntheticCorrespondences {
  Eigen::Matrix3Xd source;  // LiDAR frame, spread over a 80 m x 80 m x 10 m box around the sensor
  Eigen::Matrix3Xd target;  // pose * source + noise for inliers, random world points for outliers
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  Eigen::Index inliers = 0;  // how many columns are true correspondences
};

// A rotation of 37 deg yaw, 2 deg roll, -3 deg pitch and the given translation.
Eigen::Isometry3d samplePose(const Eigen::Vector3d& translation);

// `count` correspondences of which `outlier_ratio` are replaced by uniformly random targets
// within the world box; inliers get isotropic Gaussian noise of `noise_sigma` metres per axis.
// Inliers and outliers are interleaved at random (deterministic in `seed`).
SyntheticCorrespondences makeCorrespondences(Eigen::Index count, double outlier_ratio, double noise_sigma,
                                             const Eigen::Isometry3d& pose, std::uint64_t seed);

// Rotation angle of a^-1 b in degrees.
double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b);

}  // namespace lightloc::localize::test
