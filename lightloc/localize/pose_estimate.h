// The result every pose solver returns, and the checks and scoring the solvers share.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace lightloc::localize {

// A solved pose `target ~ pose * source` (LiDAR frame -> world). When `ok` is false the pose is
// not usable and `failure` says why (too few correspondences, degenerate geometry, no support).
struct PoseEstimate {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  std::size_t inliers = 0;     // correspondences within the solver's inlier threshold of `pose`
  std::size_t total = 0;       // correspondences passed in (before any sampling cap)
  double inlier_ratio = 0.0;   // inliers / total
  std::size_t hypotheses = 0;  // pose hypotheses the solver scored (RANSAC iterations, SC2-PCR seeds)
  // Runner-up poses, most inliers first, each distinct from `pose` and from one another (SC2-PCR
  // with Sc2PcrConfig::alternatives > 0 only): candidates for a check the solver cannot make, such
  // as how well the scan lies on a map.
  std::vector<Eigen::Isometry3d> alternatives;
  bool ok = false;
  std::string failure;
};

// Throws lightloc::InputError (prefixed with `who`) when the two sets differ in size or any
// coordinate is NaN or infinite; such input is a caller bug, not a hard frame.
void validateCorrespondences(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, std::string_view who);

// Squared distances || pose * source_i - target_i ||^2, one per column.
Eigen::VectorXd squaredResiduals(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                 const Eigen::Isometry3d& pose);

// Number of correspondences whose residual is strictly below `threshold` metres.
std::size_t countInliers(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const Eigen::Isometry3d& pose,
                         double threshold);

// Iteratively reweighted least squares on the inliers of `pose` (residual < threshold), with the
// Cauchy-like weights 1 / (1 + (r / threshold)^2) of SC2-PCR's post-refinement; stops when the
// inlier count no longer changes. Returns `pose` unchanged when the inliers are degenerate.
Eigen::Isometry3d refineOnInliers(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::Isometry3d& pose, double threshold, int max_iterations);

// Fills inliers, total, ratio and ok for the final pose of a solver (in the same frame as the
// points); ok requires at least `min_inliers` inliers that span a plane (a collinear inlier set
// leaves the rotation about its line free).
PoseEstimate scoreFinalPose(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                            const Eigen::Isometry3d& pose, double threshold, std::size_t min_inliers);

// A failed estimate carrying `reason` and the number of correspondences seen.
PoseEstimate failedEstimate(std::size_t total, std::string reason);

}  // namespace lightloc::localize
