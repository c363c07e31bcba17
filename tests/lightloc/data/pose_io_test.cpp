// KITTI / TUM pose files, times and calib, Euler convention and interpolation.
#include "lightloc/data/pose_io.h"
#include "lightloc/data/pose_math.h"
#include "lightloc/data/pose_track.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeText;

Eigen::Isometry3d utmPose(double yaw, double northing) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = test::eulerZyx(0.01, -0.02, yaw);
  pose.translation() = Eigen::Vector3d(northing, 620014.40270781, -108.013176512);
  return pose;
}

TEST(PoseIo, KittiWriteReadIsExactForUtmSizedPoses) {
  const auto dir = lightloc::test::makeTempDir();
  const std::vector<Eigen::Isometry3d> poses = {utmPose(0.3, 5735479.2240870123), utmPose(-2.9, 5735480.0000001)};
  writeKittiPoses(dir / "poses.txt", poses);
  EXPECT_FALSE(std::filesystem::exists(dir / "poses.txt.tmp"));
  const auto back = readKittiPoses(dir / "poses.txt");
  ASSERT_EQ(back.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].translation(), poses[i].translation());  // exact: shortest round-trip text
    EXPECT_LT((back[i].linear() - poses[i].linear()).norm(), 1e-14);
  }
}

TEST(PoseIo, TumWriteReadRoundTripsAndReadsQuaternionOrder) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "t.txt", "# timestamp tx ty tz qx qy qz qw\n1.5 1 2 3 0 0 0.7071067811865476 0.7071067811865476\n");
  const auto read = readTumPoses(dir / "t.txt");
  ASSERT_EQ(read.size(), 1u);
  EXPECT_DOUBLE_EQ(read[0].timestamp, 1.5);
  EXPECT_LT((read[0].pose.linear() - test::eulerZyx(0, 0, M_PI / 2)).norm(), 1e-12);
  EXPECT_EQ(read[0].pose.translation(), Eigen::Vector3d(1, 2, 3));

  const std::vector<StampedPose> poses = {{1e9 + 0.25, utmPose(0.1, 5735479.25)}, {1e9 + 0.5, utmPose(3.0, 5735479.5)}};
  writeTumPoses(dir / "out.txt", poses);
  const auto back = readTumPoses(dir / "out.txt");
  ASSERT_EQ(back.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back[i].timestamp, poses[i].timestamp);
    EXPECT_EQ(back[i].pose.translation(), poses[i].pose.translation());
    EXPECT_LT((back[i].pose.linear() - poses[i].pose.linear()).norm(), 1e-12);
  }
}

TEST(PoseIo, BadPoseFilesNameFileAndLine) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "short.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  expectInputError([&] { readKittiPoses(dir / "short.txt"); }, {(dir / "short.txt").string() + ":2", "expected 12"});
  writeText(dir / "word.txt", "1 0 0 x 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { readKittiPoses(dir / "word.txt"); }, {"word.txt:1", "not a number: \"x\""});
  writeText(dir / "scaled.txt", "2 0 0 0 0 2 0 0 0 0 2 0\n");
  expectInputError([&] { readKittiPoses(dir / "scaled.txt"); }, {"scaled.txt:1", "not a rotation"});
  writeText(dir / "nan.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { readKittiPoses(dir / "nan.txt"); }, {"nan.txt:1", "NaN"});
  writeText(dir / "empty.txt", "\n");
  expectInputError([&] { readKittiPoses(dir / "empty.txt"); }, {"empty.txt", "no poses"});
  writeText(dir / "back.txt", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  expectInputError([&] { readTumPoses(dir / "back.txt"); }, {"back.txt", "non-monotonic timestamps"});
  writeText(dir / "quat.txt", "1 0 0 0 0 0 0 2\n");
  expectInputError([&] { readTumPoses(dir / "quat.txt"); }, {"quat.txt:1", "quaternion norm"});
  writeText(dir / "times.txt", "0\n0.1\n0.1\n");
  expectInputError([&] { readTimes(dir / "times.txt"); }, {"times.txt", "non-monotonic", "time 2"});
  writeText(dir / "calib.txt", "P0: 1 0 0 0 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { readKittiCalibTr(dir / "calib.txt"); }, {"calib.txt", "no \"Tr:\""});
  expectInputError([&] { readKittiPoses(dir / "none.txt"); }, {"none.txt", "cannot open"});
}

TEST(PoseIo, KittiCalibTrIsRead) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "calib.txt", "P0: 7 0 6 0 0 7 1 0 0 0 1 0\nTr: 0 -1 0 0.1 0 0 -1 0.2 1 0 0 0.3\n");
  const Eigen::Isometry3d tr = readKittiCalibTr(dir / "calib.txt");
  Eigen::Matrix3d expected;
  expected << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  EXPECT_LT((tr.linear() - expected).norm(), 1e-15);
  EXPECT_EQ(tr.translation(), Eigen::Vector3d(0.1, 0.2, 0.3));
}

TEST(PoseMath, EulerConventionIsRzRyRx) {
  const Eigen::Isometry3d pose = poseFromXyzRpy(1, 2, 3, 0.1, -0.2, 0.3);
  EXPECT_LT((pose.linear() - test::eulerZyx(0.1, -0.2, 0.3)).norm(), 1e-15);
  EXPECT_EQ(pose.translation(), Eigen::Vector3d(1, 2, 3));
}

TEST(PoseTrack, InterpolatesLinearlyAndSlerpsAndRefusesOutsideRange) {
  const std::vector<int64_t> times = {1000, 2000};
  std::vector<Eigen::Isometry3d> poses(2, Eigen::Isometry3d::Identity());
  poses[1].linear() = test::eulerZyx(0, 0, 0.8);
  poses[1].translation() = Eigen::Vector3d(4, 0, -8);
  const PoseTrack track(times, poses, "track.csv");
  const auto mid = track.interpolate(1250);
  ASSERT_TRUE(mid.has_value());
  EXPECT_LT((mid->linear() - test::eulerZyx(0, 0, 0.2)).norm(), 1e-12);
  EXPECT_LT((mid->translation() - Eigen::Vector3d(1, 0, -2)).norm(), 1e-12);
  EXPECT_TRUE(track.nearest(1499)->isApprox(poses[0]));
  EXPECT_TRUE(track.nearest(1501)->isApprox(poses[1]));
  EXPECT_FALSE(track.interpolate(999).has_value());
  EXPECT_FALSE(track.nearest(2001).has_value());
  expectInputError([&] { PoseTrack({2, 1}, poses, "bad.csv"); }, {"bad.csv", "non-monotonic"});
}

// Issue 18: TUM and KITTI pose files refuse translations beyond +-1e8 m with file and line.
TEST(PoseIo, HugeTranslationsAreRefusedWithFileAndLine) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "huge.tum", "1.0 0 0 0 0 0 0 1\n2.0 0 -1e300 0 0 0 0 1\n");
  expectInputError([&] { readTumPoses(dir / "huge.tum"); }, {"huge.tum:2", "beyond +-1e8 m"});
  writeText(dir / "huge.txt", "1 0 0 2e8 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { readKittiPoses(dir / "huge.txt"); }, {"huge.txt:1", "beyond +-1e8 m"});
  writeText(dir / "utm.txt", "1 0 0 5.8e6 0 1 0 4.1e5 0 0 1 12\n");  // UTM-sized coordinates are fine
  EXPECT_EQ(readKittiPoses(dir / "utm.txt").size(), 1u);
}

}  // namespace
}  // namespace lightloc::data
