// Point-file readers on files written in each exact format, and their bad-input errors.
#include "lightloc/data/scan_files.h"

#include "base/error.h"
#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeBytes;
using test::writeFloats;
using test::writeText;

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(ScanFiles, KittiBinIsInterleavedXyzi) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "a.bin", {1, 2, 3, 0.5f, -4, 5, -6, 0.25f});
  const PointCloud cloud = readKittiScan(dir / "a.bin");
  ASSERT_EQ(cloud.points.size(), 2u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector4f(-4, 5, -6, 0.25f));
  EXPECT_EQ(cloud.dropped_nonfinite, 0u);
}

TEST(ScanFiles, OxfordBinIsPlanar) {
  const auto dir = lightloc::test::makeTempDir();
  // 3 points: x row, y row, z row, intensity row.
  writeFloats(dir / "1547120789640420.bin", {1, 2, 3, 10, 20, 30, 100, 200, 300, 0.1f, 0.2f, 0.3f});
  const PointCloud cloud = readOxfordScan(dir / "1547120789640420.bin");
  ASSERT_EQ(cloud.points.size(), 3u);
  EXPECT_EQ(cloud.points[0], Eigen::Vector4f(1, 10, 100, 0.1f));
  EXPECT_EQ(cloud.points[2], Eigen::Vector4f(3, 30, 300, 0.3f));
}

TEST(ScanFiles, NcltRawRecordsAreScaledAndOffset) {
  const auto dir = lightloc::test::makeTempDir();
  // raw 20000 -> 0 m, 20200 -> 1 m, 0 -> -100 m, 40000 -> 100 m; intensity 77, laser 5 (ignored).
  const uint16_t a[3] = {20000, 20200, 0}, b[3] = {40000, 19000, 20001};
  unsigned char bytes[16];
  std::memcpy(bytes, a, 6);
  bytes[6] = 77;
  bytes[7] = 5;
  std::memcpy(bytes + 8, b, 6);
  bytes[14] = 255;
  bytes[15] = 31;
  writeBytes(dir / "1326030975726043.bin", bytes, sizeof(bytes));
  const PointCloud cloud = readNcltRawScan(dir / "1326030975726043.bin");
  ASSERT_EQ(cloud.points.size(), 2u);
  EXPECT_NEAR(cloud.points[0].x(), 0.0f, 1e-5);
  EXPECT_NEAR(cloud.points[0].y(), 1.0f, 1e-5);
  EXPECT_NEAR(cloud.points[0].z(), -100.0f, 1e-5);
  EXPECT_EQ(cloud.points[0].w(), 77.0f);
  EXPECT_NEAR(cloud.points[1].x(), 100.0f, 1e-4);
  EXPECT_NEAR(cloud.points[1].y(), -5.0f, 1e-4);
  EXPECT_NEAR(cloud.points[1].z(), 0.005f, 1e-5);
  EXPECT_EQ(cloud.points[1].w(), 255.0f);
}

TEST(ScanFiles, NuscenesRecordsHaveFiveFloats) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "x.pcd.bin", {1, 2, 3, 4, 31, 5, 6, 7, 8, 0});
  const PointCloud cloud = readNuscenesScan(dir / "x.pcd.bin");
  ASSERT_EQ(cloud.points.size(), 2u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector4f(5, 6, 7, 8));
}

TEST(ScanFiles, SizeNotAMultipleOfTheRecordNamesTheFile) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "k.bin", {1, 2, 3, 4, 5});
  expectInputError([&] { readKittiScan(dir / "k.bin"); }, {(dir / "k.bin").string(), "20 bytes", "16-byte record"});
  expectInputError([&] { readOxfordScan(dir / "k.bin"); }, {"k.bin", "not a multiple"});
  writeFloats(dir / "u.pcd.bin", {1, 2, 3, 4, 5, 6});
  expectInputError([&] { readNuscenesScan(dir / "u.pcd.bin"); }, {"u.pcd.bin", "20-byte record"});
  writeBytes(dir / "n.bin", "0123456789", 10);
  expectInputError([&] { readNcltRawScan(dir / "n.bin"); }, {"n.bin", "8-byte NCLT record"});
  expectInputError([&] { readKittiScan(dir / "missing.bin"); }, {"missing.bin", "cannot open"});
}

TEST(ScanFiles, NonFinitePointsAreDroppedCountedAndWarned) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "n.bin", {1, 2, 3, 0, kNan, 0, 0, 0, 0, kInf, 0, 0, 4, 5, 6, kNan, 7, 8, 9, 1});
  test::WarningCapture warnings;
  const PointCloud cloud = readKittiScan(dir / "n.bin");
  ASSERT_EQ(cloud.points.size(), 2u);
  EXPECT_EQ(cloud.dropped_nonfinite, 3u);
  EXPECT_EQ(cloud.points[1], Eigen::Vector4f(7, 8, 9, 1));
  ASSERT_EQ(warnings.messages().size(), 1u);
  EXPECT_NE(warnings.messages()[0].find("n.bin: dropped 3 NaN/infinite points of 5"), std::string::npos);
}

TEST(ScanFiles, EmptyScanIsAnError) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "e.bin", {});
  expectInputError([&] { readKittiScan(dir / "e.bin"); }, {"e.bin", "empty scan"});
  writeFloats(dir / "allnan.bin", {kNan, 0, 0, 0});
  test::WarningCapture warnings;
  expectInputError([&] { readKittiScan(dir / "allnan.bin"); }, {"allnan.bin", "all 1 points are NaN"});
}

TEST(ScanFiles, PcdAsciiAndBinary) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "a.pcd",
            "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
            "WIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n1 2 3 4\nnan 0 0 1\n-1.5 2.5 -3.5 7\n");
  test::WarningCapture warnings;
  const PointCloud ascii = readPcdScan(dir / "a.pcd");
  ASSERT_EQ(ascii.points.size(), 2u);
  EXPECT_EQ(ascii.dropped_nonfinite, 1u);
  EXPECT_EQ(ascii.points[1], Eigen::Vector4f(-1.5f, 2.5f, -3.5f, 7));

  // Binary with a leading double field, x/y/z as float, intensity as uint8, and a padding field.
  std::string header =
      "VERSION 0.7\nFIELDS t x y z intensity pad\nSIZE 8 4 4 4 1 1\nTYPE F F F F U U\n"
      "COUNT 1 1 1 1 1 3\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary\n";
  std::string bytes = header;
  for (int i = 0; i < 2; ++i) {
    const double t = 9.0;
    const float xyz[3] = {1.0f + i, 2.0f, -3.0f * i};
    const unsigned char tail[4] = {static_cast<unsigned char>(200 + i), 0, 0, 0};
    bytes.append(reinterpret_cast<const char*>(&t), 8);
    bytes.append(reinterpret_cast<const char*>(xyz), 12);
    bytes.append(reinterpret_cast<const char*>(tail), 4);
  }
  writeBytes(dir / "b.pcd", bytes.data(), bytes.size());
  const PointCloud binary = readPcdScan(dir / "b.pcd");
  ASSERT_EQ(binary.points.size(), 2u);
  EXPECT_EQ(binary.points[1], Eigen::Vector4f(2, 2, -3, 201));

  writeBytes(dir / "short.pcd", bytes.data(), bytes.size() - 1);
  expectInputError([&] { readPcdScan(dir / "short.pcd"); }, {"short.pcd", "need 48"});
  writeText(dir / "lzf.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary_compressed\n");
  expectInputError([&] { readPcdScan(dir / "lzf.pcd"); }, {"lzf.pcd", "\"binary_compressed\" is not supported"});
  writeText(dir / "noz.pcd", "FIELDS x y\nSIZE 4 4\nTYPE F F\nPOINTS 1\nDATA ascii\n1 2\n");
  expectInputError([&] { readPcdScan(dir / "noz.pcd"); }, {"noz.pcd", "no x, y and z"});
  writeText(dir / "count.pcd", "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 2\nDATA ascii\n1 2 3\n");
  expectInputError([&] { readPcdScan(dir / "count.pcd"); }, {"count.pcd", "header says 2 points"});
}

// Issue 18: one finite point far outside the voxel grid (9,000 m, 1e30) is dropped at load with a
// warning naming the file and the count, like a NaN, instead of failing the frame (or batch) later.
TEST(ScanFiles, FarPointsAreDroppedWithAWarning) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "far.bin", {1, 2, 3, 0, 9000, 0, 0, 0, 0, 0, 1e30f, 0, -999, 999, 0, 1});
  test::WarningCapture warnings;
  const PointCloud cloud = readKittiScan(dir / "far.bin");
  ASSERT_EQ(cloud.points.size(), 2u);
  EXPECT_EQ(cloud.dropped_far, 2u);
  EXPECT_EQ(cloud.read(), 4u);
  ASSERT_EQ(warnings.messages().size(), 1u);
  EXPECT_NE(warnings.messages()[0].find("far.bin"), std::string::npos) << warnings.messages()[0];
  EXPECT_NE(warnings.messages()[0].find("dropped 2 points farther than 1000 m"), std::string::npos)
      << warnings.messages()[0];
  writeFloats(dir / "allfar.bin", {5000, 0, 0, 0});
  expectInputError([&] { readKittiScan(dir / "allfar.bin"); }, {"allfar.bin", "empty scan", "farther than 1000 m"});
}

// Issue 18: absurd point counts in PCD/PLY headers are checked against the file size before any
// allocation (they gave std::bad_alloc / vector::reserve, exit 1).
TEST(ScanFiles, AbsurdHeaderCountsAreRefusedBeforeAllocating) {
  const auto dir = lightloc::test::makeTempDir();
  const std::string pcd = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n";
  for (const char* count : {"4000000000", "-5", "18446744073709551615", "99999999999999999999999"}) {
    writeText(dir / "n.pcd", pcd + "POINTS " + count + "\nDATA binary\n0123456789ab");
    expectInputError([&] { readPcdScan(dir / "n.pcd"); }, {"n.pcd", "POINTS"});
    writeText(dir / "a.pcd", pcd + "POINTS " + count + "\nDATA ascii\n1 2 3\n");
    expectInputError([&] { readPcdScan(dir / "a.pcd"); }, {"a.pcd", "POINTS"});
    writeText(dir / "w.pcd", pcd + "WIDTH " + count + "\nHEIGHT 1\nDATA ascii\n1 2 3\n");
    expectInputError([&] { readPcdScan(dir / "w.pcd"); }, {"w.pcd", "WIDTH"});
    writeText(dir / "n.ply", std::string("ply\nformat binary_little_endian 1.0\nelement vertex ") + count +
                                 "\nproperty float x\nproperty float y\nproperty float z\nend_header\n0123456789ab");
    expectInputError([&] { readPlyScan(dir / "n.ply"); }, {"n.ply", "vertex"});
  }
  // WIDTH x HEIGHT that overflows 64 bits.
  writeText(dir / "wh.pcd", pcd + "WIDTH 4294967296\nHEIGHT 4294967296\nDATA ascii\n1 2 3\n");
  expectInputError([&] { readPcdScan(dir / "wh.pcd"); }, {"wh.pcd"});
}

// Issue 18: binary PCD data beyond the POINTS records was ignored silently; now a warning names it.
TEST(ScanFiles, BinaryPcdDataBeyondPointsIsWarnedAbout) {
  const auto dir = lightloc::test::makeTempDir();
  std::string bytes = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 1\nDATA binary\n";
  const float xyz[6] = {1, 2, 3, 4, 5, 6};
  bytes.append(reinterpret_cast<const char*>(xyz), sizeof xyz);
  writeBytes(dir / "extra.pcd", bytes.data(), bytes.size());
  test::WarningCapture warnings;
  EXPECT_EQ(readPcdScan(dir / "extra.pcd").points.size(), 1u);
  ASSERT_EQ(warnings.messages().size(), 1u);
  EXPECT_NE(warnings.messages()[0].find("extra.pcd: 12 bytes of binary data after the 1 points"), std::string::npos)
      << warnings.messages()[0];
}

// Issue 18: garbage bytes in a header are quoted, escaped and cut in the message, never echoed raw.
TEST(ScanFiles, GarbageHeaderBytesAreQuotedEscapedAndCut) {
  const auto dir = lightloc::test::makeTempDir();
  std::string garbage = "\x1b[2J\x01\xff";
  garbage += std::string(200, 'A');
  writeText(dir / "g.pcd", "FIELDS x y z\n" + garbage + "\nDATA ascii\n");
  try {
    readPcdScan(dir / "g.pcd");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("\"\\x1b[2J\\x01\\xff"), std::string::npos) << m;
    EXPECT_EQ(m.find('\x1b'), std::string::npos) << "raw escape byte in the message";
    EXPECT_NE(m.find("AAA\"..."), std::string::npos) << m;
    EXPECT_LT(m.size(), 200u) << m;
  }
}

TEST(ScanFiles, BalmOriginalPcdFrameLoads) {
  const auto file = lightloc::test::sharedDataDir() / "balm-realworld-ouster" / "full0_original.pcd";
  ASSERT_TRUE(std::filesystem::exists(file)) << "shared data missing: " << file;
  const PointCloud cloud = readPcdScan(file);
  EXPECT_EQ(cloud.points.size() + cloud.dropped_nonfinite, 73452u);
}

TEST(ScanFiles, PlyAsciiAndBinaryEndianness) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "a.ply",
            "ply\nformat ascii 1.0\ncomment test\nelement camera 1\nproperty float f\nelement vertex 2\n"
            "property float x\nproperty float y\nproperty float z\nproperty uchar intensity\nelement face 0\n"
            "property list uchar int vertex_indices\nend_header\n0.5\n1 2 3 40\n4 5 6 50\n");
  const PointCloud ascii = readPlyScan(dir / "a.ply");
  ASSERT_EQ(ascii.points.size(), 2u);
  EXPECT_EQ(ascii.points[1], Eigen::Vector4f(4, 5, 6, 50));

  for (const bool big : {false, true}) {
    std::string bytes = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                        " 1.0\nelement edge 1\nproperty list uchar int ends\nelement vertex 1\nproperty double x\n"
                        "property float y\nproperty float z\nend_header\n";
    auto append = [&bytes, big](const void* p, size_t n) {
      std::string field(static_cast<const char*>(p), n);
      if (big) std::reverse(field.begin(), field.end());
      bytes += field;
    };
    const unsigned char items = 2;
    const int32_t ends[2] = {7, 8};
    const double x = -2.25;
    const float y = 3.5f, z = 1e3f;
    append(&items, 1);
    append(&ends[0], 4);
    append(&ends[1], 4);
    append(&x, 8);
    append(&y, 4);
    append(&z, 4);
    const auto file = dir / (big ? "be.ply" : "le.ply");
    writeBytes(file, bytes.data(), bytes.size());
    const PointCloud cloud = readPlyScan(file);
    ASSERT_EQ(cloud.points.size(), 1u) << file;
    EXPECT_EQ(cloud.points[0], Eigen::Vector4f(-2.25f, 3.5f, 1e3f, 0)) << file;
    writeBytes(dir / "cut.ply", bytes.data(), bytes.size() - 2);
    expectInputError([&] { readPlyScan(dir / "cut.ply"); }, {"cut.ply", "truncated"});
  }
  writeText(dir / "bad.ply", "plyx\n");
  expectInputError([&] { readPlyScan(dir / "bad.ply"); }, {"bad.ply", "not a PLY file"});
}

TEST(ScanFiles, PointFileDispatchesOnExtension) {
  const auto dir = lightloc::test::makeTempDir();
  writeFloats(dir / "a.bin", {1, 2, 3, 4});
  EXPECT_EQ(readPointFile(dir / "a.bin").points.size(), 1u);
  writeFloats(dir / "a.xyz", {1, 2, 3, 4});
  expectInputError([&] { readPointFile(dir / "a.xyz"); }, {"a.xyz", "unknown point-file extension"});
}

}  // namespace
}  // namespace lightloc::data
