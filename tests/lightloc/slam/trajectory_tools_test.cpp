// Tests of the artificial drift and trajectory error helpers.
#include "lightloc/slam/trajectory_tools.h"
#include "tests/lightloc/slam/loop_trajectory.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::slam {
namespace {

double yawOf(const Eigen::Isometry3d& pose) { return std::atan2(pose.linear()(1, 0), pose.linear()(0, 0)); }

TEST(TrajectoryTools, ZeroDriftReproducesTheGroundTruth) {
  const auto truth = test::roundedRectangleLoop(100.0, 50.0, 10.0, 1.0);
  const auto odometry = addDrift(truth, DriftOptions{});
  ASSERT_EQ(odometry.size(), truth.size());
  EXPECT_LT(meanPositionError(odometry, truth), 1e-6);
}

TEST(TrajectoryTools, ScaleErrorLengthensThePath) {
  const auto truth = test::roundedRectangleLoop(100.0, 50.0, 10.0, 1.0);
  DriftOptions drift;
  drift.scale_error = 0.05;
  EXPECT_NEAR(pathLength(addDrift(truth, drift)), 1.05 * pathLength(truth), 1e-6);
}

TEST(TrajectoryTools, YawBiasAccumulatesPerMetre) {
  std::vector<Eigen::Isometry3d> straight;
  for (int i = 0; i <= 100; ++i) {
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = Eigen::Vector3d(i, 0.0, 0.0);
    straight.push_back(pose);
  }
  DriftOptions drift;
  drift.yaw_bias_per_metre = 1e-3;
  const auto odometry = addDrift(straight, drift);
  EXPECT_NEAR(yawOf(odometry.back()), 0.1, 1e-9);     // 100 m at 1 mrad/m.
  EXPECT_NEAR(pathLength(odometry), 100.0, 1e-9);     // Heading drift bends the path, it does not lengthen it.
  EXPECT_GT(odometry.back().translation().y(), 4.0);  // Bending left by ~ L^2 * bias / 2 = 5 m.
}

TEST(TrajectoryTools, NoiseIsSeededAndDeterministic) {
  const auto truth = test::roundedRectangleLoop(100.0, 50.0, 10.0, 1.0);
  DriftOptions drift;
  drift.translation_noise_per_metre = 0.05;
  drift.rotation_noise_per_step = 1e-3;
  drift.seed = 1;
  const auto a = addDrift(truth, drift);
  const auto b = addDrift(truth, drift);
  drift.seed = 2;
  const auto c = addDrift(truth, drift);
  EXPECT_EQ(meanPositionError(a, b), 0.0);
  EXPECT_GT(meanPositionError(a, c), 0.01);
}

TEST(TrajectoryTools, RejectsBadInput) {
  const auto truth = test::roundedRectangleLoop(100.0, 50.0, 10.0, 1.0);
  EXPECT_THROW(positionErrors(truth, std::vector<Eigen::Isometry3d>(3)), InputError);
  DriftOptions drift;
  drift.rotation_noise_per_step = -1.0;
  EXPECT_THROW(addDrift(truth, drift), InputError);
  auto broken = truth;
  broken[4].translation().x() = std::nan("");
  EXPECT_THROW(addDrift(broken, DriftOptions{}), InputError);
}

}  // namespace
}  // namespace lightloc::slam
