// Robust point-to-point ICP of a scan against the voxel-hashed local map (the registration step
// of KISS-ICP): Gauss-Newton on SE(3) with Geman-McClure weights.
#pragma once

#include "lightloc/slam/voxel_hash_map.h"

#include <Eigen/Geometry>

#include <vector>

namespace lightloc::slam {

struct IcpSolverOptions {
  int max_iterations = 500;             // Gauss-Newton iterations at most.
  double convergence_criterion = 1e-4;  // Stop when the norm of the 6-D increment falls below it.
  int num_threads = 1;                  // Threads for the correspondence search and the normal equations.
};

// SE(3) exponential of the twist [rho; omega] (translation part first).
Eigen::Isometry3d se3Exp(const Eigen::Matrix<double, 6, 1>& twist);

// Aligns `source` (sensor frame) to `map` starting from `initial_guess`, using correspondences
// closer than max_correspondence_distance and the Geman-McClure kernel of scale `kernel_scale`.
// Returns the sensor-to-world pose; an empty map returns the initial guess unchanged.
Eigen::Isometry3d alignPointsToMap(const std::vector<Eigen::Vector3d>& source, const VoxelHashMap& map,
                                   const Eigen::Isometry3d& initial_guess, double max_correspondence_distance,
                                   double kernel_scale, const IcpSolverOptions& options);

}  // namespace lightloc::slam
