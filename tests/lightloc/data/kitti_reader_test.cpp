// KITTI layout reader: sensor- and camera-frame poses, times, frame ranges, bad input; the real BALM sample.
#include "lightloc/data/pose_io.h"
#include "lightloc/data/sequence.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <thread>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeFloats;
using test::writeText;

// Writes n scans of 2 points and poses translating 1 m along x per frame.
SequenceSpec writeKitti(const std::filesystem::path& dir, size_t n, bool times = true) {
  std::string poses, time_lines;
  for (size_t i = 0; i < n; ++i) {
    char name[32];  // room for any size_t: GCC's -Wformat-truncation counts 20 digits
    std::snprintf(name, sizeof(name), "%06zu.bin", i);
    writeFloats(dir / "velodyne" / name, {static_cast<float>(i), 0, 0, 1, 0, 1, 0, 2});
    poses += "1 0 0 " + std::to_string(i) + " 0 1 0 0 0 0 1 0\n";
    time_lines += std::to_string(0.5 * static_cast<double>(i)) + "\n";
  }
  writeText(dir / "poses.txt", poses);
  if (times) writeText(dir / "times.txt", time_lines);
  SequenceSpec spec;
  spec.name = "k";
  spec.path = dir;
  spec.format = "kitti";
  return spec;
}

TEST(KittiReader, ReadsFramesPosesTimesAndLoadsPointsLazily) {
  const auto dir = lightloc::test::makeTempDir();
  const Sequence seq = openSequence(writeKitti(dir, 4));
  ASSERT_EQ(seq.size(), 4u);
  EXPECT_EQ(seq.name(), "k");
  EXPECT_DOUBLE_EQ(seq.frame(3).timestamp, 1.5);
  EXPECT_EQ(seq.frame(2).sensor_to_world.translation(), Eigen::Vector3d(2, 0, 0));
  EXPECT_EQ(seq.frame(2).file, dir / "velodyne" / "000002.bin");
  EXPECT_DOUBLE_EQ(seq.pathLength(), 3.0);
  EXPECT_DOUBLE_EQ(seq.duration(), 1.5);
  std::filesystem::remove(dir / "velodyne" / "000001.bin");  // lazily loaded: frame 1 is only read on demand
  EXPECT_EQ(seq.loadPoints(3).points[0], Eigen::Vector4f(3, 0, 0, 1));
  expectInputError([&] { seq.loadPoints(1); }, {"000001.bin", "cannot open"});
}

TEST(KittiReader, FrameRangeAndDefaultPeriodWithoutTimes) {
  const auto dir = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(dir, 5, /*times=*/false);
  spec.first_frame = 1;
  spec.last_frame = 3;
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_DOUBLE_EQ(seq.frame(0).timestamp, 0.1);
  EXPECT_EQ(seq.frame(2).sensor_to_world.translation().x(), 3.0);
  spec.last_frame = 5;
  expectInputError([&] { openSequence(spec); }, {dir.string(), "outside the sequence's frames 0..4"});
}

// Issue 18: a folder named like a scan (velodyne/000003.bin/) was skipped without a word.
TEST(KittiReader, FolderNamedLikeAScanIsWarnedAbout) {
  const auto dir = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(dir, 3);
  std::filesystem::create_directories(dir / "velodyne" / "000003.bin");
  test::WarningCapture warnings;
  EXPECT_EQ(openSequence(spec).size(), 3u);
  ASSERT_EQ(warnings.messages().size(), 1u);
  EXPECT_NE(warnings.messages()[0].find("skipped 1 entries named *.bin that are not regular files"), std::string::npos)
      << warnings.messages()[0];
}

// Issue 18: a pose with a 1e300 translation is refused by the reader with file and line, not
// reported later as a bad coordinate_scale.
TEST(KittiReader, HugeTranslationIsRefusedWithFileAndLine) {
  const auto dir = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(dir, 3);
  writeText(dir / "poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1e300 0 1 0 0 0 0 1 0\n1 0 0 2 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { openSequence(spec); }, {"poses.txt:2", "translation", "beyond +-1e8 m"});
}

TEST(KittiReader, CameraFramePosesAreConvertedWithTr) {
  const auto dir = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(dir, 2);
  // Tr maps velodyne (x fwd, y left, z up) to camera (x right, y down, z fwd).
  writeText(dir / "calib.txt", "Tr: 0 -1 0 0 0 0 -1 0 1 0 0 0\n");
  // Camera moved 2 m forward (camera z) at frame 1.
  writeText(dir / "poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 2\n");
  spec.options = {{"pose_frame", "camera"}};
  const Sequence seq = openSequence(spec);
  // In the velodyne world frame that is 2 m along x (forward).
  EXPECT_LT((seq.frame(1).sensor_to_world.translation() - Eigen::Vector3d(2, 0, 0)).norm(), 1e-12);
  EXPECT_TRUE(seq.frame(0).sensor_to_world.isApprox(Eigen::Isometry3d::Identity()));
  std::filesystem::remove(dir / "calib.txt");
  expectInputError([&] { openSequence(spec); }, {"calib.txt", "cannot open"});
  spec.options = {{"pose_frame", "world"}};
  expectInputError([&] { openSequence(spec); }, {dir.string(), "pose_frame", "\"world\""});
}

TEST(KittiReader, BadLayoutsNameTheFile) {
  const auto dir = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(dir, 3);
  writeText(dir / "poses.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 1 0 1 0 0 0 0 1 0\n");
  expectInputError([&] { openSequence(spec); }, {"000002.bin", "frame 2 has no pose", "poses.txt"});
  std::string four_poses;
  for (int i = 0; i < 4; ++i) four_poses += "1 0 0 0 0 1 0 0 0 0 1 0\n";
  writeText(dir / "poses.txt", four_poses);
  expectInputError([&] { openSequence(spec); }, {"poses.txt", "4 poses but only 3 scans"});
  writeKitti(dir, 3);
  writeText(dir / "times.txt", "0\n0.2\n0.1\n");
  expectInputError([&] { openSequence(spec); }, {"times.txt", "non-monotonic timestamps"});
  writeText(dir / "times.txt", "0\n0.2\n");
  expectInputError([&] { openSequence(spec); }, {"times.txt", "2 times for 3 scans"});
  std::filesystem::remove(dir / "poses.txt");
  expectInputError([&] { openSequence(spec); }, {"no pose file", "poses.txt"});
  spec.options = {{"posse", "p.txt"}};
  expectInputError([&] { openSequence(spec); }, {dir.string(), "unknown field \"posse\""});
  const auto empty = lightloc::test::makeTempDir();
  spec.path = empty;
  spec.options = nlohmann::json::object();
  expectInputError([&] { openSequence(spec); }, {(empty / "velodyne").string(), "does not exist"});
}

TEST(KittiReader, LoadPointsIsSafeFromManyThreads) {
  const auto dir = lightloc::test::makeTempDir();
  const Sequence seq = openSequence(writeKitti(dir, 16));
  std::vector<std::thread> threads;
  std::vector<int> wrong(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&seq, &wrong, t] {
      for (int round = 0; round < 50; ++round) {
        for (size_t i = 0; i < seq.size(); ++i) {
          if (seq.loadPoints(i).points[0].x() != static_cast<float>(i)) ++wrong[t];
        }
      }
    });
  }
  for (auto& thread : threads) thread.join();
  EXPECT_EQ(wrong, std::vector<int>(4, 0));
  const Sequence tail = seq.slice(10, 15);
  EXPECT_EQ(tail.size(), 6u);
  EXPECT_EQ(tail.loadPoints(0).points[0].x(), 10.0f);
  expectInputError([&] { seq.slice(3, 16); }, {"sequence k", "outside 0..15"});
}

TEST(KittiReader, FindsPosesInKittisOwnTree) {
  const auto root = lightloc::test::makeTempDir();
  SequenceSpec spec = writeKitti(root / "sequences" / "07", 2);
  std::filesystem::create_directories(root / "poses");
  std::filesystem::rename(root / "sequences" / "07" / "poses.txt", root / "poses" / "07.txt");
  EXPECT_EQ(openSequence(spec).size(), 2u);
}

TEST(KittiReader, RealBalmSampleLoadsAllFramesWithFinitePointsAndPoses) {
  const auto dir = lightloc::test::sharedDataDir() / "balm-realworld-ouster";
  ASSERT_TRUE(std::filesystem::exists(dir / "poses.txt")) << "shared data missing: " << dir;
  SequenceSpec spec;
  spec.name = "balm";
  spec.path = dir;
  spec.format = "kitti";
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 177u);
  EXPECT_NEAR(seq.duration(), 88.0, 0.5);
  EXPECT_NEAR(seq.pathLength(), 74.5, 0.5);  // the README's checked figure
  for (size_t i = 0; i < seq.size(); ++i) {
    const auto& pose = seq.frame(i).sensor_to_world;
    ASSERT_TRUE(pose.matrix().allFinite()) << i;
    ASSERT_LT((pose.linear().transpose() * pose.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-12) << i;
    const PointCloud cloud = seq.loadPoints(i);
    ASSERT_GT(cloud.points.size(), 30000u) << i;
    ASSERT_EQ(cloud.dropped_nonfinite, 0u) << i;
    for (const auto& p : cloud.points) ASSERT_TRUE(p.allFinite()) << i;
  }
}

}  // namespace
}  // namespace lightloc::data
