// Trajectory helpers for tests and the fusion demo: artificial odometry drift from ground truth,
// path length and position errors, so that fusion can be shown on any sequence with poses.
#pragma once

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace lightloc::slam {

struct DriftOptions {
  double yaw_bias_per_metre = 0.0;           // Heading error [rad] added per metre travelled.
  double scale_error = 0.0;                  // Relative translation error (0.01: every step 1 % too long).
  double translation_noise_per_metre = 0.0;  // Std. dev. [m] of per-axis step noise, per metre of step.
  double rotation_noise_per_step = 0.0;      // Std. dev. [rad] of per-axis rotation noise at every step.
  std::uint64_t seed = 0;                    // Seeds the std::mt19937_64 drawing the noise.
};

// Turns a ground-truth trajectory into a drifting odometry one: every relative motion is scaled,
// rotated about its frame's z axis by the yaw bias, perturbed by seeded noise and re-chained from
// ground[0]. Throws InputError for non-finite poses or options.
std::vector<Eigen::Isometry3d> addDrift(const std::vector<Eigen::Isometry3d>& ground_truth,
                                        const DriftOptions& options);

// Sum of the distances between consecutive positions.
double pathLength(const std::vector<Eigen::Isometry3d>& poses);

// Per-frame Euclidean distance between the positions of `estimate` and `reference` (same size
// required, else InputError).
std::vector<double> positionErrors(const std::vector<Eigen::Isometry3d>& estimate,
                                   const std::vector<Eigen::Isometry3d>& reference);

// Mean of positionErrors (0 for empty trajectories).
double meanPositionError(const std::vector<Eigen::Isometry3d>& estimate,
                         const std::vector<Eigen::Isometry3d>& reference);

}  // namespace lightloc::slam
