// The class-centre and training-mean baselines.
#include "lightloc/localize/baselines.h"

#include "base/error.h"

#include <Eigen/SVD>

#include <limits>

namespace lightloc::localize {

Eigen::Matrix3d meanRotation(std::span<const Eigen::Matrix3d> rotations) {
  if (rotations.empty()) return Eigen::Matrix3d::Identity();
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) sum += r;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  // The reflection guard: the nearest matrix must be a rotation (det +1), not a reflection.
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0) d(2, 2) = -1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

uint32_t nearestClassXY(const std::vector<Eigen::Vector3d>& centres, const Eigen::Vector3d& position) {
  if (centres.empty()) throw InputError("baselines: the model has no class centre");
  uint32_t best = 0;
  double best_distance = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < centres.size(); ++c) {
    const double d = (position.head<2>() - centres[c].head<2>()).squaredNorm();
    if (d < best_distance) {  // strict: the lowest index wins ties, as train::nearestCentre
      best_distance = d;
      best = static_cast<uint32_t>(c);
    }
  }
  return best;
}

BaselineReference makeBaselineReference(const Eigen::Vector3d& mean, const std::vector<Eigen::Vector3d>& centres,
                                        const std::vector<Eigen::Isometry3d>& training_poses) {
  if (centres.empty()) throw InputError("baselines: the model has no class centre");
  if (training_poses.empty()) throw InputError("baselines: no training pose to average orientations over");
  BaselineReference reference;
  reference.mean = mean;
  std::vector<std::vector<Eigen::Matrix3d>> per_class(centres.size());
  std::vector<Eigen::Matrix3d> all;
  for (const Eigen::Isometry3d& pose : training_poses) {
    per_class[nearestClassXY(centres, pose.translation() - mean)].push_back(pose.linear());
    all.push_back(pose.linear());
  }
  reference.mean_rotation = meanRotation(all);
  for (std::size_t c = 0; c < centres.size(); ++c) {
    reference.class_centres.push_back(centres[c] + mean);
    reference.class_rotations.push_back(per_class[c].empty() ? reference.mean_rotation : meanRotation(per_class[c]));
    reference.class_frames.push_back(per_class[c].size());
  }
  return reference;
}

Eigen::Isometry3d classCentrePose(const BaselineReference& reference, uint32_t predicted_class) {
  if (predicted_class >= reference.class_centres.size()) {
    throw InputError("baselines: class " + std::to_string(predicted_class) + " but the model has " +
                     std::to_string(reference.class_centres.size()) + " classes");
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = reference.class_rotations[predicted_class];
  pose.translation() = reference.class_centres[predicted_class];
  return pose;
}

Eigen::Isometry3d trainingMeanPose(const BaselineReference& reference) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = reference.mean_rotation;
  pose.translation() = reference.mean;
  return pose;
}

}  // namespace lightloc::localize
