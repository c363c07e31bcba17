// Trivial localizers scored beside every model (issue: "baselines beside every result"): a
// pipeline that does not beat them has learned nothing worth its cost.
//  - class_centre: position = the centre of the classifier's predicted cluster, orientation = the
//    mean orientation of the training frames of that cluster;
//  - training_mean: position = the training mean, orientation = the mean training orientation.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace lightloc::localize {

inline const std::string kClassCentreBaseline = "class_centre";
inline const std::string kTrainingMeanBaseline = "training_mean";

// What the baselines predict from, built once from the model and its training poses.
struct BaselineReference {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();               // training mean, world frame
  Eigen::Matrix3d mean_rotation = Eigen::Matrix3d::Identity();  // mean of all training orientations
  std::vector<Eigen::Vector3d> class_centres;                   // world frame, one per class
  std::vector<Eigen::Matrix3d> class_rotations;                 // mean orientation of each class
  std::vector<std::size_t> class_frames;                        // training frames per class
};

// The chordal L2 mean of rotations (the rotation nearest, in Frobenius norm, to their arithmetic
// mean, by SVD); identity for an empty set.
Eigen::Matrix3d meanRotation(std::span<const Eigen::Matrix3d> rotations);

// The index of the centre nearest `position` in x-y (both in the same frame), the lowest index on
// ties, as the training labels are made (train::nearestCentre, kXY). InputError without centres.
uint32_t nearestClassXY(const std::vector<Eigen::Vector3d>& centres, const Eigen::Vector3d& position);

// Labels each training pose by its nearest centre in x-y (as the training labels are made,
// train::LabelMetric::kXY) and averages orientations per class; a class without a training frame
// takes the overall mean. `centres` are mean-centred, as the model stores them. InputError when
// there is no training pose or no centre.
BaselineReference makeBaselineReference(const Eigen::Vector3d& mean, const std::vector<Eigen::Vector3d>& centres,
                                        const std::vector<Eigen::Isometry3d>& training_poses);

// The class-centre baseline's pose for a frame the classifier put in `predicted_class`
// (InputError for a class the reference does not have).
Eigen::Isometry3d classCentrePose(const BaselineReference& reference, uint32_t predicted_class);

// The training-mean baseline's pose (the same for every frame).
Eigen::Isometry3d trainingMeanPose(const BaselineReference& reference);

}  // namespace lightloc::localize
