// The scene-coordinate oracle: the regressor's output replaced by the ground truth (the pooled
// world coordinates of the stride-8 voxels from the frame's true pose, exactly the training
// target), optionally degraded. Run through the real localizer path, it tells what the rest of
// the pipeline (voxelization, pooling, mean handling, solver, metrics) can do with perfect or
// known-bad scene coordinates (docs/solvers.md).
#pragma once

#include <Eigen/Core>

#include <cstdint>

namespace lightloc::localize {

// How the oracle degrades the true scene coordinates (all off: the exact oracle).
struct OracleOptions {
  double noise_sigma_m = 0.0;     // Gaussian noise added to every coordinate, per axis, metres
  double outlier_fraction = 0.0;  // this share of the voxels (rounded) gets the true coordinate of
                                  // another, randomly chosen voxel of the same frame: a plausible but
                                  // wrong world point, as a confused regressor predicts
  bool constant = false;          // every voxel gets the frame's mean true coordinate: the
                                  // per-frame-constant predictor an untrained regressor converges to
  uint64_t seed = 0;              // with the frame key, fixes the draws
};

// InputError naming the field for a negative or non-finite noise or a fraction outside [0, 1].
void validateOracle(const OracleOptions& options);

// Degrades `coordinates` (3 x N, metres) in place: constant first, then outliers, then noise. The
// draws depend only on (options.seed, frame_key), so a frame degrades the same way in every run.
void degradeOracle(Eigen::Matrix3Xd& coordinates, const OracleOptions& options, uint64_t frame_key);

}  // namespace lightloc::localize
