// Oxford / QEOxford: ins.csv interpolation through the extrinsics chain against hand-computed poses,
// and the .h5 ground truth in both layouts (written here with the HDF5 C API).
#include "lightloc/data/sequence.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::data {
namespace {

using test::eulerZyx;
using test::expectInputError;
using test::writeFloats;
using test::writeText;

const char* kInsHeader =
    "timestamp,ins_status,latitude,longitude,altitude,northing,easting,down,utm_zone,velocity_north,velocity_east,"
    "velocity_down,roll,pitch,yaw\n";

// One INS row: position (northing, easting, down) and attitude (roll, pitch, yaw).
std::string insRow(long long t, double n, double e, double d, double roll, double pitch, double yaw) {
  char line[512];
  std::snprintf(line, sizeof(line),
                "%lld,INS_SOLUTION_GOOD,51.76,-1.26,110.0,%.6f,%.6f,%.6f,30U,0,0,0,%.9f,%.9f,%.9f\n", t, n, e, d, roll,
                pitch, yaw);
  return line;
}

SequenceSpec oxfordSpec(const std::filesystem::path& dir, const std::string& format = "oxford") {
  SequenceSpec spec;
  spec.name = "ox";
  spec.path = dir;
  spec.format = format;
  return spec;
}

void writeOxfordScan(const std::filesystem::path& dir, long long t) {
  writeFloats(dir / "velodyne_left" / (std::to_string(t) + ".bin"), {1, 2, 10, 20, 100, 200, 5, 6});
}

Eigen::Isometry3d isometry(const Eigen::Matrix3d& r, const Eigen::Vector3d& t) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = r;
  pose.translation() = t;
  return pose;
}

TEST(OxfordReader, InsIsInterpolatedAndChainedThroughTheExtrinsics) {
  const auto dir = lightloc::test::makeTempDir();
  // INS moves 4 m north and turns 0.4 rad in yaw between t = 1 s and 2 s.
  writeText(dir / "gps" / "ins.csv", std::string(kInsHeader) + insRow(1000000, 5735000, 620000, -3, 0, 0, 0) +
                                         insRow(2000000, 5735004, 620000, -3, 0, 0, 0.4));
  writeOxfordScan(dir, 1250000);
  SequenceSpec spec = oxfordSpec(dir);
  // Simple extrinsics (stereo frame): INS at x = 1, LiDAR at y = 2 turned 90 deg in yaw.
  spec.options = {{"poses", "ins"},
                  {"extrinsics", {{"ins", {1, 0, 0, 0, 0, 0}}, {"velodyne_left", {0, 2, 0, 0, 0, M_PI / 2}}}}};
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_DOUBLE_EQ(seq.frame(0).timestamp, 1.25);
  // Hand computation: at s = 0.25, T_world_ins = (Rz(0.1), (5735001, 620000, -3)); T_ins_laser =
  // (Rz(pi/2), (-1, 2, 0)); so R = Rz(0.1 + pi/2) and t = t_ins + Rz(0.1) (-1, 2, 0).
  const double c = std::cos(0.1), s = std::sin(0.1);
  const Eigen::Vector3d expected_t(5735001 - c - 2 * s, 620000 - s + 2 * c, -3);
  const auto& pose = seq.frame(0).sensor_to_world;
  EXPECT_LT((pose.translation() - expected_t).norm(), 1e-6);
  EXPECT_LT((pose.linear() - eulerZyx(0, 0, 0.1 + M_PI / 2)).norm(), 1e-9);
  EXPECT_EQ(seq.loadPoints(0).points[1], Eigen::Vector4f(2, 20, 200, 6));
}

TEST(OxfordReader, DefaultExtrinsicsAreTheSdkOnes) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "gps" / "ins.csv",
            std::string(kInsHeader) + insRow(0, 0, 0, 0, 0, 0, 0) + insRow(10, 0, 0, 0, 0, 0, 0));
  writeOxfordScan(dir, 5);
  SequenceSpec spec = oxfordSpec(dir);
  spec.options = {{"poses", "ins"}};
  const auto pose = openSequence(spec).frame(0).sensor_to_world;
  // robotcar-dataset-sdk extrinsics/velodyne_left.txt and ins.txt (x y z roll pitch yaw in the stereo frame).
  const Eigen::Isometry3d stereo_velo =
      isometry(eulerZyx(-0.0053948, -0.041998, -3.1337), {-0.60072, -0.34077, -0.26837});
  const Eigen::Isometry3d stereo_ins = isometry(eulerZyx(-0.0125, 0.0400, 0.0050), {-1.7132, 0.1181, 1.1948});
  EXPECT_TRUE(pose.isApprox(stereo_ins.inverse() * stereo_velo, 1e-12));
}

TEST(OxfordReader, FramesOutsideTheInsRangeFailOrAreDropped) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "gps" / "ins.csv",
            std::string(kInsHeader) + insRow(100, 0, 0, 0, 0, 0, 0) + insRow(200, 1, 0, 0, 0, 0, 0));
  writeOxfordScan(dir, 50);
  writeOxfordScan(dir, 150);
  writeOxfordScan(dir, 250);
  SequenceSpec spec = oxfordSpec(dir);
  spec.options = {{"poses", "ins"}};
  expectInputError([&] { openSequence(spec); }, {(dir / "velodyne_left" / "50.bin").string(), "no pose",
                                                 "outside the pose time range [100, 200]", "ins.csv"});
  spec.options["unposed_frames"] = "drop";
  test::WarningCapture warnings;
  const Sequence seq = openSequence(spec);
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_EQ(seq.frame(0).file.filename(), "150.bin");
  ASSERT_EQ(warnings.messages().size(), 1u);
  EXPECT_NE(warnings.messages()[0].find("dropped 2 of 3 frames"), std::string::npos);
}

TEST(OxfordReader, BadInsFilesNameTheFile) {
  const auto dir = lightloc::test::makeTempDir();
  writeOxfordScan(dir, 150);
  SequenceSpec spec = oxfordSpec(dir);
  spec.options = {{"poses", "ins"}};
  writeText(dir / "gps" / "ins.csv",
            std::string(kInsHeader) + insRow(200, 0, 0, 0, 0, 0, 0) + insRow(100, 1, 0, 0, 0, 0, 0));
  expectInputError([&] { openSequence(spec); }, {"ins.csv", "non-monotonic timestamps"});
  writeText(dir / "gps" / "ins.csv", "timestamp,northing,easting,down,roll,pitch\n1,2,3,4,5,6\n");
  expectInputError([&] { openSequence(spec); }, {"ins.csv:1", "no column 'yaw'"});
  writeText(dir / "gps" / "ins.csv", std::string(kInsHeader) + "100,GOOD,0,0\n");
  expectInputError([&] { openSequence(spec); }, {"ins.csv:2", "expected 15 columns"});
  writeText(dir / "velodyne_left" / "notatime.bin", std::string(32, '\0'));
  expectInputError([&] { openSequence(spec); }, {"notatime.bin", "UNIX timestamp"});
}

TEST(OxfordReader, H5GroundTruthRowMajorFloat64) {
  const auto dir = lightloc::test::makeTempDir();
  const Eigen::Isometry3d a = isometry(eulerZyx(0.01, 0.02, 1.0), {5735479.2240870, 620014.4027078, -108.0131765});
  const Eigen::Isometry3d b = isometry(eulerZyx(0.0, 0.0, 1.1), {5735480.125, 620015.0, -108.0});
  test::writeH5(dir / "velodyne_left_False.h5", {1547120789640420, 1547120789690199},
                {test::rowMajor3x4(a), test::rowMajor3x4(b)}, /*as_float32=*/false);
  writeOxfordScan(dir, 1547120789640420);
  writeOxfordScan(dir, 1547120789690199);
  const Sequence seq = openSequence(oxfordSpec(dir));
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_EQ(seq.frame(0).sensor_to_world.translation(), a.translation());  // exact in double
  EXPECT_TRUE(seq.frame(1).sensor_to_world.isApprox(b, 1e-14));
  EXPECT_DOUBLE_EQ(seq.frame(1).timestamp, 1547120789.690199);
  std::filesystem::remove(dir / "velodyne_left" / "1547120789690199.bin");
  expectInputError([&] { openSequence(oxfordSpec(dir)); },
                   {"1547120789690199.bin", "velodyne_left_False.h5", "does not exist"});
}

TEST(OxfordReader, QeoxfordH5IsFloat32RotationThenTranslation) {
  const auto dir = lightloc::test::makeTempDir();
  const Eigen::Matrix3d r = eulerZyx(0, 0, 0.5);
  std::vector<double> row;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) row.push_back(r(i, j));
  }
  // float32 quantises northing to 0.5 m at this magnitude: 5735479.5 is exact.
  row.insert(row.end(), {5735479.5, 620014.4375, -108.0});
  test::writeH5(dir / "velodyne_left_calibrateFalse.h5", {10}, {row}, /*as_float32=*/true);
  writeOxfordScan(dir, 10);
  const Sequence seq = openSequence(oxfordSpec(dir, "qeoxford"));
  ASSERT_EQ(seq.size(), 1u);
  EXPECT_EQ(seq.frame(0).sensor_to_world.translation(), Eigen::Vector3d(5735479.5, 620014.4375, -108.0));
  EXPECT_LT((seq.frame(0).sensor_to_world.linear() - r).norm(), 1e-6);  // float32 rotation
}

TEST(OxfordReader, BadH5FilesNameTheFileAndDataset) {
  const auto dir = lightloc::test::makeTempDir();
  writeOxfordScan(dir, 10);
  expectInputError([&] { openSequence(oxfordSpec(dir)); }, {"velodyne_left_False.h5", "does not exist", "\"ins\""});
  writeText(dir / "velodyne_left_False.h5", "not hdf5");
  expectInputError([&] { openSequence(oxfordSpec(dir)); }, {"velodyne_left_False.h5", "not a readable HDF5 file"});
  test::writeH5(dir / "velodyne_left_False.h5", {10, 20}, {std::vector<double>(12, 0.0)}, false);
  expectInputError([&] { openSequence(oxfordSpec(dir)); },
                   {"velodyne_left_False.h5", "2 valid_timestamps but 1 poses"});
  test::writeH5(dir / "velodyne_left_False.h5", {10}, {std::vector<double>(12, 0.0)}, false);
  expectInputError([&] { openSequence(oxfordSpec(dir)); }, {"velodyne_left_False.h5", "poses row 0", "not a rotation"});
  const Eigen::Isometry3d id = Eigen::Isometry3d::Identity();
  test::writeH5(dir / "velodyne_left_False.h5", {20, 10}, {test::rowMajor3x4(id), test::rowMajor3x4(id)}, false);
  writeOxfordScan(dir, 20);
  expectInputError([&] { openSequence(oxfordSpec(dir)); }, {"velodyne_left_False.h5", "non-monotonic timestamps"});
}

}  // namespace
}  // namespace lightloc::data
