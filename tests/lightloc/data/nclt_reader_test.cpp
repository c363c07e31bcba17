// NCLT: raw velodyne_sync scans, groundtruth_<date>.csv (NaN rows dropped, nearest sample) and the .h5.
#include "lightloc/data/sequence.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeText;

void writeRawScan(const std::filesystem::path& dir, int64_t utime) {
  const uint16_t xyz[3] = {20200, 20000, 19800};  // (1, 0, -1) m
  unsigned char record[8];
  std::memcpy(record, xyz, 6);
  record[6] = 9;
  record[7] = 0;
  test::writeBytes(dir / "velodyne_sync" / (std::to_string(utime) + ".bin"), record, sizeof(record));
}

SequenceSpec ncltSpec(const std::filesystem::path& dir) {
  SequenceSpec spec;
  spec.name = "2012-01-22";
  spec.path = dir;
  spec.format = "nclt";
  return spec;
}

TEST(NcltReader, GroundTruthCsvNearestSampleWithNanRowsDropped) {
  const auto root = lightloc::test::makeTempDir();
  const auto dir = root / "2012-01-22";
  writeRawScan(dir, 1000);
  writeRawScan(dir, 1600);
  // The ground truth sits next to the date folder, as NCLT ships it; the first row is NaN.
  writeText(root / "groundtruth_2012-01-22.csv",
            "900,nan,nan,nan,nan,nan,nan\n"
            "1100,1,2,3,0,0,0.5\n"
            "1500,5,6,7,0.1,0.2,0.3\n"
            "2000,9,9,9,0,0,0\n");
  SequenceSpec spec = ncltSpec(dir);
  spec.options = {{"poses", "groundtruth"}, {"unposed_frames", "drop"}};
  test::WarningCapture warnings;
  const Sequence seq = openSequence(spec);
  // utime 1000 is before the first valid row (1100) once the NaN row is dropped.
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_DOUBLE_EQ(seq.frame(0).timestamp, 1600e-6);
  EXPECT_EQ(seq.frame(0).sensor_to_world.translation(), Eigen::Vector3d(5, 6, 7));  // nearest: 1500, not 2000
  EXPECT_LT((seq.frame(0).sensor_to_world.linear() - test::eulerZyx(0.1, 0.2, 0.3)).norm(), 1e-12);
  const PointCloud cloud = seq.loadPoints(0);
  ASSERT_EQ(cloud.points.size(), 1u);
  EXPECT_LT((cloud.points[0] - Eigen::Vector4f(1, 0, -1, 9)).norm(), 1e-4);

  spec.options.erase("unposed_frames");
  expectInputError([&] { openSequence(spec); },
                   {"1000.bin", "outside the pose time range", "groundtruth_2012-01-22.csv"});
}

TEST(NcltReader, H5GroundTruthWithRawScans) {
  const auto dir = lightloc::test::makeTempDir() / "2012-02-02";
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = test::eulerZyx(0, 0, -1.2);
  pose.translation() = Eigen::Vector3d(-104.29, -381.45, 8.23);
  test::writeH5(dir / "velodyne_left_False.h5", {1328200000000000}, {test::rowMajor3x4(pose)}, false);
  writeRawScan(dir, 1328200000000000);
  const Sequence seq = openSequence(ncltSpec(dir));
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_TRUE(seq.frame(0).sensor_to_world.isApprox(pose, 1e-14));
  EXPECT_EQ(seq.loadPoints(0).points.size(), 1u);
}

TEST(NcltReader, BadInputNamesTheFile) {
  const auto dir = lightloc::test::makeTempDir() / "2012-03-31";
  writeRawScan(dir, 10);
  SequenceSpec spec = ncltSpec(dir);
  spec.options = {{"poses", "groundtruth"}};
  expectInputError([&] { openSequence(spec); }, {"groundtruth_2012-03-31.csv", "(set options.groundtruth)"});
  writeText(dir / "groundtruth_2012-03-31.csv", "1,2,3\n");
  expectInputError([&] { openSequence(spec); }, {"groundtruth_2012-03-31.csv:1", "expected 7 columns"});
  writeText(dir / "groundtruth_2012-03-31.csv", "5,0,0,0,0,0,0\n4,0,0,0,0,0,0\n");
  expectInputError([&] { openSequence(spec); }, {"groundtruth_2012-03-31.csv", "non-monotonic"});
  spec.options = {{"points", "lidar"}};
  expectInputError([&] { openSequence(spec); }, {dir.string(), "options.points"});
  spec.options = nlohmann::json::object();
  expectInputError([&] { openSequence(spec); }, {"velodyne_left_False.h5", "does not exist"});
}

}  // namespace
}  // namespace lightloc::data
