// Tests of the built-in LiDAR odometry (voxel map, SE(3) exponential, KISS-ICP style tracking).
#include "lightloc/slam/icp_odometry.h"
#include "lightloc/slam/trajectory_tools.h"
#include "tests/lightloc/slam/synthetic_lidar.h"

#include "base/error.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace lightloc::slam {
namespace {

double rotationAngle(const Eigen::Matrix3d& r) { return std::acos(std::clamp(0.5 * (r.trace() - 1.0), -1.0, 1.0)); }

TEST(VoxelHashMap, NearestSearchesTheNeighbouringVoxelsAndCapsEachVoxel) {
  VoxelHashMap map(1.0, 2);
  map.addPoints({{0.1, 0.1, 0.1}, {0.2, 0.2, 0.2}, {0.3, 0.3, 0.3}, {1.5, 0.5, 0.5}});
  EXPECT_EQ(map.voxelCount(), 2u);
  EXPECT_EQ(map.points().size(), 3u);  // The third point in voxel (0,0,0) exceeded the cap.
  const auto [p, d2] = map.nearest({1.2, 0.5, 0.5});
  EXPECT_EQ(p, Eigen::Vector3d(1.5, 0.5, 0.5));
  EXPECT_NEAR(d2, 0.09, 1e-12);
  EXPECT_TRUE(std::isinf(map.nearest({5.0, 5.0, 5.0}).second));  // Outside the 27 voxels.
  map.removeFar(Eigen::Vector3d(2.0, 0.5, 0.5), 1.0);
  EXPECT_EQ(map.voxelCount(), 1u);
  EXPECT_THROW(VoxelHashMap(0.0, 2), InputError);
  EXPECT_THROW(VoxelHashMap(1.0, 0), InputError);
}

TEST(VoxelHashMap, DownsampleKeepsTheFirstPointPerVoxel) {
  const std::vector<Eigen::Vector3d> points = {{0.1, 0, 0}, {0.4, 0, 0}, {-0.1, 0, 0}, {0.6, 0, 0}};
  const auto kept = voxelDownsample(points, 0.5);
  ASSERT_EQ(kept.size(), 3u);
  EXPECT_EQ(kept[0], points[0]);
  EXPECT_EQ(kept[1], points[2]);
  EXPECT_EQ(kept[2], points[3]);
  EXPECT_THROW(voxelDownsample(points, -1.0), InputError);
}

TEST(IcpRegistration, Se3ExpMatchesRotationAndIntegratedTranslation) {
  Eigen::Matrix<double, 6, 1> twist;
  twist << 1.0, 0.0, 0.0, 0.0, 0.0, std::numbers::pi / 2;  // Quarter turn while moving 1 along the arc.
  const Eigen::Isometry3d T = se3Exp(twist);
  EXPECT_NEAR(rotationAngle(T.linear()), std::numbers::pi / 2, 1e-12);
  EXPECT_NEAR(T.translation().x(), 2.0 / std::numbers::pi, 1e-12);
  EXPECT_NEAR(T.translation().y(), 2.0 / std::numbers::pi, 1e-12);
  EXPECT_TRUE(se3Exp(Eigen::Matrix<double, 6, 1>::Zero()).isApprox(Eigen::Isometry3d::Identity()));
}

TEST(IcpRegistration, RecoversAKnownOffsetAgainstAStaticMap) {
  const test::SyntheticWorld world = test::makeStreetWorld(-40.0, 60.0, 5);
  const Eigen::Isometry3d truth = test::weavingDrive(11, 1.0).back();
  const auto scan = test::castScan(world, truth, test::LidarModel{}, 1);
  std::vector<Eigen::Vector3d> source;
  for (const auto& p : scan) source.push_back(p.cast<double>());
  VoxelHashMap map(1.0, 20);
  std::vector<Eigen::Vector3d> world_points;
  for (const auto& p : voxelDownsample(source, 0.5)) world_points.push_back(truth * p);
  map.addPoints(world_points);
  Eigen::Isometry3d guess = truth;
  guess.translate(Eigen::Vector3d(0.3, -0.2, 0.05));
  guess.rotate(Eigen::AngleAxisd(0.03, Eigen::Vector3d::UnitZ()));
  const Eigen::Isometry3d estimate =
      alignPointsToMap(voxelDownsample(source, 1.5), map, guess, 2.0, 0.5, IcpSolverOptions{});
  EXPECT_LT((estimate.translation() - truth.translation()).norm(), 0.03);
  EXPECT_LT(rotationAngle(estimate.linear().transpose() * truth.linear()), 0.002);
  // Splitting the work over threads only changes the summation order.
  IcpSolverOptions threaded;
  threaded.num_threads = 2;
  const Eigen::Isometry3d parallel = alignPointsToMap(voxelDownsample(source, 1.5), map, guess, 2.0, 0.5, threaded);
  EXPECT_LT((parallel.translation() - estimate.translation()).norm(), 1e-6);
  EXPECT_LT(rotationAngle(parallel.linear().transpose() * estimate.linear()), 1e-7);
}

TEST(IcpOdometry, TracksASyntheticDriveWithSmallDrift) {
  const int frames = 50;
  const std::vector<Eigen::Isometry3d> truth = test::weavingDrive(frames, 1.0);
  const test::SyntheticWorld world = test::makeStreetWorld(-60.0, 120.0, 3);
  IcpOdometry odometry(IcpConfig{});
  double seconds = 0.0;
  std::size_t points = 0;
  for (int i = 0; i < frames; ++i) {
    const auto scan = test::castScan(world, truth[i], test::LidarModel{}, 100 + i);
    points += scan.size();
    const auto start = std::chrono::steady_clock::now();
    odometry.registerFrame(scan);
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  ASSERT_EQ(odometry.poses().size(), static_cast<std::size_t>(frames));
  std::vector<Eigen::Isometry3d> relative_truth;
  for (const auto& pose : truth) relative_truth.push_back(truth.front().inverse() * pose);
  const double distance = pathLength(relative_truth);
  const std::vector<double> errors = positionErrors(odometry.poses(), relative_truth);
  const double final_rotation_error =
      rotationAngle(odometry.poses().back().linear().transpose() * relative_truth.back().linear());
  std::printf(
      "ICP odometry: %d frames, %.0f points/scan, %.1f frames/s, final drift %.3f m over %.1f m (%.3f %%), "
      "final rotation error %.4f deg\n",
      frames, static_cast<double>(points) / frames, frames / seconds, errors.back(), distance,
      100.0 * errors.back() / distance, final_rotation_error * 180.0 / std::numbers::pi);
  // Bound: < 1 % of the distance travelled at every frame, < 0.5 deg heading error at the end.
  for (int i = 0; i < frames; ++i) EXPECT_LT(errors[i], 0.01 * distance) << "frame " << i;
  EXPECT_LT(final_rotation_error, 0.5 * std::numbers::pi / 180.0);
}

// Frames 4 m apart from the first one on: without the second frame's offset search the constant-
// velocity model starts at zero motion and ICP, 4 m from the truth, stays near the start (the
// default scene's test drive did); with it the drive is tracked. A sensor at rest keeps still.
TEST(IcpOdometry, ASensorAlreadyMovingFourMetresPerFrameIsTracked) {
  const int frames = 12;
  const std::vector<Eigen::Isometry3d> truth = test::weavingDrive(frames, 4.0);
  const test::SyntheticWorld world = test::makeStreetWorld(-60.0, 160.0, 5);
  auto finalError = [&](const IcpConfig& config) {
    IcpOdometry odometry(config);
    for (int i = 0; i < frames; ++i)
      odometry.registerFrame(test::castScan(world, truth[i], test::LidarModel{}, 300 + i));
    return (odometry.poses().back().translation() - (truth.front().inverse() * truth.back()).translation()).norm();
  };
  const double distance = (truth.back().translation() - truth.front().translation()).norm();
  ASSERT_GT(distance, 40.0);
  EXPECT_LT(finalError(IcpConfig{}), 0.01 * distance);
  IcpConfig no_search;
  no_search.initial_search_m = 0.0;
  EXPECT_GT(finalError(no_search), 0.2 * distance);  // the failure the search removes

  // At rest: every frame the same place, and the search must not invent a motion.
  IcpOdometry still(IcpConfig{});
  for (int i = 0; i < 4; ++i) still.registerFrame(test::castScan(world, truth.front(), test::LidarModel{}, 400 + i));
  EXPECT_LT(still.poses().back().translation().norm(), 0.05);
}

TEST(IcpOdometry, RejectsBadConfigAndEmptyScans) {
  IcpConfig bad;
  bad.voxel_size = 0.0;
  EXPECT_THROW(IcpOdometry{bad}, InputError);
  bad = IcpConfig{};
  bad.min_range = 200.0;
  EXPECT_THROW(IcpOdometry{bad}, InputError);
  bad = IcpConfig{};
  bad.solver.num_threads = 0;
  EXPECT_THROW(IcpOdometry{bad}, InputError);
  bad = IcpConfig{};
  bad.initial_search_m = -1.0;
  EXPECT_THROW(IcpOdometry{bad}, InputError);
  bad = IcpConfig{};
  bad.initial_search_step_m = 0.0;
  EXPECT_THROW(IcpOdometry{bad}, InputError);
  IcpOdometry odometry(IcpConfig{});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THAT(
      [&] {
        odometry.registerFrame({{nan, 0.f, 0.f}, {500.f, 0.f, 0.f}});
      },
      ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("frame 0 has no finite point")));
  EXPECT_TRUE(odometry.poses().empty());
}

}  // namespace
}  // namespace lightloc::slam
