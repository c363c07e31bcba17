// Classical RANSAC over 3-point minimal sets, the alternative to SC2-PCR.
#pragma once

#include "lightloc/localize/pose_estimate.h"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>

namespace lightloc::localize {

// Defaults follow the Open3D correspondence-RANSAC wrapper the LightLoc authors define (but do
// not call) in utils/pose_util.py: 100,000 iterations, confidence 0.999, edge-length check 0.9,
// 0.6 m threshold. Local optimisation and min_inliers are ours (docs/solvers.md).
struct RansacConfig {
  double inlier_threshold = 0.6;        // metres; residual strictly below counts as inlier
  int max_iterations = 100000;          // upper bound on minimal samples drawn
  double confidence = 0.999;            // stop once an all-inlier sample was drawn with this probability
  double edge_length_similarity = 0.9;  // prefilter: each edge ratio source/target in [s, 1/s]; 0 disables
  int refinement_iterations = 10;       // IRLS rounds on each new best sample's inliers (local optimisation)
  std::size_t min_inliers = 10;         // fewer inliers than this -> ok = false
  std::uint64_t seed = 0;               // std::mt19937_64 seed; same seed, same pose
};

// Robustly fits `target ~ pose * source` (one correspondence per column). Throws InputError for
// mismatched sizes, non-finite points or an invalid config; returns ok = false with a reason for
// too few correspondences, collinear geometry or no supported hypothesis.
PoseEstimate solveRansac(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                         const RansacConfig& config = {});

// Throws InputError naming the first RansacConfig field that is out of range.
void validateConfig(const RansacConfig& config);

}  // namespace lightloc::localize
