// Input checks, residuals, inlier counting and robust refinement shared by the pose solvers.
#include "lightloc/localize/pose_estimate.h"

#include "base/error.h"
#include "lightloc/localize/rigid_fit.h"

#include <utility>
#include <vector>

namespace lightloc::localize {
namespace {

Eigen::Matrix3Xd selectColumns(const Eigen::Matrix3Xd& points, const std::vector<Eigen::Index>& columns) {
  Eigen::Matrix3Xd selected(3, static_cast<Eigen::Index>(columns.size()));
  for (std::size_t k = 0; k < columns.size(); ++k) selected.col(static_cast<Eigen::Index>(k)) = points.col(columns[k]);
  return selected;
}

void requireFinite(const Eigen::Matrix3Xd& points, std::string_view who, std::string_view field) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    if (!points.col(i).allFinite()) {
      throw InputError(std::string(who) + ": " + std::string(field) + " point " + std::to_string(i) +
                       " is not finite (NaN or infinity)");
    }
  }
}

}  // namespace

void validateCorrespondences(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, std::string_view who) {
  if (source.cols() != target.cols()) {
    throw InputError(std::string(who) + ": source has " + std::to_string(source.cols()) + " points but target has " +
                     std::to_string(target.cols()));
  }
  requireFinite(source, who, "source");
  requireFinite(target, who, "target");
}

Eigen::VectorXd squaredResiduals(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                 const Eigen::Isometry3d& pose) {
  return (((pose.linear() * source).colwise() + pose.translation()) - target).colwise().squaredNorm().transpose();
}

std::size_t countInliers(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target, const Eigen::Isometry3d& pose,
                         double threshold) {
  return static_cast<std::size_t>((squaredResiduals(source, target, pose).array() < threshold * threshold).count());
}

Eigen::Isometry3d refineOnInliers(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                                  const Eigen::Isometry3d& pose, double threshold, int max_iterations) {
  Eigen::Isometry3d refined = pose;
  std::size_t previous_inliers = 0;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    const Eigen::VectorXd squared = squaredResiduals(source, target, refined);
    std::vector<Eigen::Index> inliers;
    for (Eigen::Index i = 0; i < squared.size(); ++i) {
      if (squared(i) < threshold * threshold) inliers.push_back(i);
    }
    if (inliers.size() == previous_inliers) break;
    previous_inliers = inliers.size();
    Eigen::VectorXd weights(static_cast<Eigen::Index>(inliers.size()));
    for (std::size_t k = 0; k < inliers.size(); ++k) {
      weights(static_cast<Eigen::Index>(k)) = 1.0 / (1.0 + squared(inliers[k]) / (threshold * threshold));
    }
    const RigidFit fit = fitRigid(selectColumns(source, inliers), selectColumns(target, inliers), weights);
    if (fit.degenerate) break;
    refined = fit.pose;
  }
  return refined;
}

PoseEstimate scoreFinalPose(const Eigen::Matrix3Xd& source, const Eigen::Matrix3Xd& target,
                            const Eigen::Isometry3d& pose, double threshold, std::size_t min_inliers) {
  PoseEstimate estimate;
  estimate.pose = pose;
  estimate.total = static_cast<std::size_t>(source.cols());
  const Eigen::VectorXd squared = squaredResiduals(source, target, pose);
  std::vector<Eigen::Index> inliers;
  for (Eigen::Index i = 0; i < squared.size(); ++i) {
    if (squared(i) < threshold * threshold) inliers.push_back(i);
  }
  estimate.inliers = inliers.size();
  estimate.inlier_ratio =
      estimate.total ? static_cast<double>(estimate.inliers) / static_cast<double>(estimate.total) : 0.0;
  if (estimate.inliers < min_inliers) {
    estimate.failure =
        "only " + std::to_string(estimate.inliers) + " inliers (minimum " + std::to_string(min_inliers) + ")";
  } else if (!spansPlane(selectColumns(source, inliers))) {
    estimate.failure = "degenerate geometry: the inlier source points are collinear";
  } else {
    estimate.ok = true;
  }
  return estimate;
}

PoseEstimate failedEstimate(std::size_t total, std::string reason) {
  PoseEstimate estimate;
  estimate.total = total;
  estimate.failure = std::move(reason);
  return estimate;
}

}  // namespace lightloc::localize
