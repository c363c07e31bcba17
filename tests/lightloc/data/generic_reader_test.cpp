// Generic sequences: PCD/PLY folders with TUM or KITTI pose files.
#include "lightloc/data/pose_io.h"
#include "lightloc/data/sequence.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeText;

void writeAsciiPcd(const std::filesystem::path& file, float x) {
  writeText(file, "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n" +
                      std::to_string(x) + " 0 0\n");
}

TEST(GenericReader, PcdFolderWithTumPoses) {
  const auto dir = lightloc::test::makeTempDir();
  for (int i = 0; i < 3; ++i)
    writeAsciiPcd(dir / "scans" / ("scan" + std::to_string(i) + ".pcd"), static_cast<float>(i));
  writeText(dir / "traj.tum", "0.0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1\n1.0 2 0 0 0 0 0 1\n");
  SequenceSpec spec;
  spec.name = "g";
  spec.path = dir;
  spec.format = "generic";
  spec.options = {{"points", "scans"}, {"poses", "traj.tum"}, {"pose_format", "tum"}};
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_DOUBLE_EQ(seq.frame(2).timestamp, 1.0);
  EXPECT_EQ(seq.frame(2).sensor_to_world.translation(), Eigen::Vector3d(2, 0, 0));
  EXPECT_EQ(seq.loadPoints(2).points[0], Eigen::Vector4f(2, 0, 0, 0));

  writeText(dir / "traj.tum", "0.0 0 0 0 0 0 0 1\n0.5 1 0 0 0 0 0 1\n");
  expectInputError([&] { openSequence(spec); }, {"scan2.pcd", "frame 2 has no pose", "traj.tum"});
  writeText(dir / "scans" / "x.ply", "ply\n");
  expectInputError([&] { openSequence(spec); }, {"scans", "both .pcd and .ply"});
  std::filesystem::remove(dir / "scans" / "x.ply");
  spec.options.erase("pose_format");
  expectInputError([&] { openSequence(spec); }, {"options.pose_format", "missing"});
}

TEST(GenericReader, PlyFolderWithKittiPosesAndTimes) {
  const auto dir = lightloc::test::makeTempDir();
  for (int i = 0; i < 2; ++i) {
    writeText(dir / (std::to_string(i) + ".ply"),
              "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
              "end_header\n" +
                  std::to_string(i) + " 1 1\n");
  }
  writeKittiPoses(dir / "poses.txt", {Eigen::Isometry3d::Identity(), Eigen::Isometry3d(Eigen::Translation3d(0, 3, 0))});
  writeText(dir / "times.txt", "10\n10.25\n");
  SequenceSpec spec;
  spec.name = "p";
  spec.path = dir;
  spec.format = "generic";
  spec.options = {{"poses", "poses.txt"}, {"pose_format", "kitti"}, {"times", "times.txt"}};
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_DOUBLE_EQ(seq.frame(1).timestamp, 10.25);
  EXPECT_EQ(seq.frame(1).sensor_to_world.translation(), Eigen::Vector3d(0, 3, 0));
  EXPECT_EQ(seq.loadPoints(1).points[0], Eigen::Vector4f(1, 1, 1, 0));
  spec.options["pose_format"] = "evo";
  expectInputError([&] { openSequence(spec); }, {"options.pose_format", "\"evo\""});
}

}  // namespace
}  // namespace lightloc::data
