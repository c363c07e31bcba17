// The class-centre and training-mean baselines: chordal mean rotations, nearest-centre (x-y)
// classes, and the poses they predict.
#include "lightloc/localize/baselines.h"

#include "base/error.h"
#include "lightloc/localize/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lightloc::localize {
namespace {

Eigen::Isometry3d poseAt(double x, double y, double yaw_deg) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(x, y, 0.0);
  return pose;
}

TEST(MeanRotation, IsTheMiddleOfSymmetricYawsAndARotation) {
  const std::vector<Eigen::Matrix3d> yaws = {poseAt(0, 0, 10).linear(), poseAt(0, 0, 30).linear(),
                                             poseAt(0, 0, 20).linear()};
  const Eigen::Matrix3d mean = meanRotation(yaws);
  EXPECT_NEAR(orientationErrorDeg(Eigen::Quaterniond(mean), Eigen::Quaterniond(poseAt(0, 0, 20).linear())), 0.0, 1e-6);
  EXPECT_NEAR(mean.determinant(), 1.0, 1e-12);
  // Across the +-180 deg seam the mean is 180 deg, not 0 (a naive average of angles gives 0).
  const std::vector<Eigen::Matrix3d> seam = {poseAt(0, 0, 170).linear(), poseAt(0, 0, -170).linear()};
  EXPECT_NEAR(
      orientationErrorDeg(Eigen::Quaterniond(meanRotation(seam)), Eigen::Quaterniond(poseAt(0, 0, 180).linear())), 0.0,
      1e-6);
  EXPECT_TRUE(meanRotation({}).isIdentity());
}

TEST(BaselineReference, AveragesOrientationsPerNearestCentre) {
  const Eigen::Vector3d mean(1000, 2000, 0);
  // Two classes: west (x < 0, heading 0 deg) and east (x > 0, heading 90 deg); class 2 is empty.
  const std::vector<Eigen::Vector3d> centres = {{-50, 0, 0}, {50, 0, 0}, {0, 500, 0}};
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 5; ++i) poses.push_back(poseAt(1000 - 60 + i, 2000, -2.0 + i));
  for (int i = 0; i < 3; ++i) poses.push_back(poseAt(1000 + 40 + i, 2000, 89.0 + i));
  const BaselineReference reference = makeBaselineReference(mean, centres, poses);
  EXPECT_EQ(reference.class_frames, (std::vector<std::size_t>{5, 3, 0}));
  const Eigen::Isometry3d west = classCentrePose(reference, 0);
  EXPECT_LT((west.translation() - Eigen::Vector3d(950, 2000, 0)).norm(), 1e-9);
  EXPECT_NEAR(poseError(poseAt(0, 0, 0), west).orientation_deg, 0.0, 1e-6);
  EXPECT_NEAR(poseError(poseAt(0, 0, 90), classCentrePose(reference, 1)).orientation_deg, 0.0, 1e-6);
  // The empty class falls back to the mean of all training orientations.
  EXPECT_TRUE(classCentrePose(reference, 2).linear().isApprox(reference.mean_rotation, 1e-12));
  const Eigen::Isometry3d everywhere = trainingMeanPose(reference);
  EXPECT_EQ(everywhere.translation(), mean);
  EXPECT_THROW(classCentrePose(reference, 3), InputError);
  EXPECT_THROW(makeBaselineReference(mean, centres, {}), InputError);
  EXPECT_THROW(makeBaselineReference(mean, {}, poses), InputError);
}

TEST(BaselineReference, LabelsByXYDistanceAsTraining) {
  // A frame at x = 12: in 3-D nearest to centre 0 (12 m; centre 1 is 31 m away, 30 m higher), in
  // x-y nearest to centre 1 (8 m). Training labels in x-y, so must the baseline.
  const std::vector<Eigen::Vector3d> centres = {{0, 0, 0}, {20, 0, 30}};
  const BaselineReference reference = makeBaselineReference(Eigen::Vector3d::Zero(), centres, {poseAt(12, 0, 0)});
  EXPECT_EQ(reference.class_frames, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(nearestClassXY(centres, {12, 0, 0}), 1u);
  EXPECT_EQ(nearestClassXY(centres, {9, 0, 0}), 0u);
  EXPECT_EQ(nearestClassXY(centres, {10, 0, 5}), 0u);  // a tie goes to the lowest index
  EXPECT_THROW(nearestClassXY({}, {0, 0, 0}), InputError);
}

}  // namespace
}  // namespace lightloc::localize
