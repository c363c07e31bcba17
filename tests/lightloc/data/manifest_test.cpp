// Manifest reading/writing: path resolution, round trip, and an error naming the file and field
// for every malformed manifest.
#include "lightloc/data/manifest.h"

#include "base/error.h"
#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <fstream>

namespace lightloc::data {
namespace {

using test::expectInputError;
using test::writeText;

const char* kManifest = R"({"name": "demo", "sensor": "HDL-32E", "voxel_size": 0.3,
  "train": [{"name": "drive1", "path": "drive1", "format": "kitti", "first_frame": 0, "last_frame": 119,
             "options": {"pose_frame": "camera"}}],
  "test": [{"name": "drive2", "path": "../elsewhere/drive2", "format": "oxford"}]})";

TEST(Manifest, ResolvesPathsAgainstTheManifestFolder) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "sets" / "demo.json", kManifest);
  const Manifest m = readManifest(dir / "sets" / "demo.json");
  EXPECT_EQ(m.name, "demo");
  EXPECT_EQ(m.sensor, "HDL-32E");
  EXPECT_DOUBLE_EQ(m.voxel_size, 0.3);
  ASSERT_EQ(m.train.size(), 1u);
  ASSERT_EQ(m.test.size(), 1u);
  EXPECT_EQ(m.train[0].path, dir / "sets" / "drive1");
  EXPECT_EQ(m.test[0].path, dir / "elsewhere" / "drive2");
  EXPECT_EQ(m.train[0].first_frame, 0u);
  EXPECT_EQ(m.train[0].last_frame, 119u);
  EXPECT_FALSE(m.test[0].first_frame.has_value());
  EXPECT_EQ(m.train[0].options.at("pose_frame"), "camera");
  EXPECT_TRUE(m.test[0].options.is_object());
  EXPECT_EQ(m.file, dir / "sets" / "demo.json");
}

TEST(Manifest, WriteThenReadRoundTripsWithRelativePaths) {
  const auto dir = lightloc::test::makeTempDir();
  Manifest m;
  m.name = "sim";
  m.sensor = "VLP-16";
  m.voxel_size = 0.25;
  SequenceSpec a;
  a.name = "a";
  a.path = dir / "data" / "a";
  a.format = "generic";
  a.last_frame = 9;
  a.options = {{"poses", "poses.txt"}, {"pose_format", "kitti"}};
  m.train.push_back(a);
  writeManifest(m, dir / "out" / ".." / "m.json");
  EXPECT_FALSE(std::filesystem::exists(dir / "m.json.tmp"));
  const auto raw = nlohmann::json::parse(std::ifstream(dir / "m.json"));
  EXPECT_EQ(raw["train"][0]["path"], "data/a");
  const Manifest back = readManifest(dir / "m.json");
  ASSERT_EQ(back.train.size(), 1u);
  EXPECT_EQ(back.train[0].path, a.path);
  EXPECT_EQ(back.train[0].last_frame, 9u);
  EXPECT_FALSE(back.train[0].first_frame.has_value());
  EXPECT_EQ(back.train[0].options, a.options);
  EXPECT_TRUE(back.test.empty());
}

struct BadManifest {
  const char* json;
  const char* expected;  // part of the message besides the file name
};

TEST(Manifest, EveryMalformedManifestNamesTheFileAndField) {
  const auto dir = lightloc::test::makeTempDir();
  const BadManifest cases[] = {
      {R"({"sensor": "x", "voxel_size": 0.25, "train": [], "test": []})", "name: missing"},
      {R"({"name": "n", "voxel_size": 0.25, "train": [], "test": []})", "sensor: missing"},
      {R"({"name": "n", "sensor": "x", "train": [], "test": []})", "voxel_size: missing"},
      {R"({"name": "n", "sensor": "x", "voxel_size": "big", "train": [], "test": []})", "voxel_size: must be a number"},
      {R"({"name": "n", "sensor": "x", "voxel_size": -1, "train": [], "test": []})", "voxel_size: must be positive"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "test": []})", "train: missing"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [], "test": []})", "both empty"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "format": "kitti"}], "test": []})",
       "train[0].path: missing"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [], "test": [{"name": "a", "path": "p"}]})",
       "test[0].format: missing"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "path": "p", "format": "lidar"}],
          "test": []})",
       "unknown format \"lidar\""},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "path": "p", "format": "kitti",
          "frist_frame": 3}], "test": []})",
       "unknown field \"frist_frame\""},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "path": "p", "format": "kitti",
          "first_frame": -3}], "test": []})",
       "first_frame: must be a non-negative integer"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "path": "p", "format": "kitti",
          "first_frame": 5, "last_frame": 4}], "test": []})",
       "first_frame 5 is after last_frame 4"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [{"name": "a", "path": "p", "format": "kitti",
          "options": []}], "test": []})",
       "options: must be a JSON object"},
      {R"({"name": "n", "sensor": "x", "voxel_size": 0.25, "train": [], "test": [], "extra": 1})", "unknown field"},
      {R"({"name": "n", )", "invalid JSON"},
  };
  int index = 0;
  for (const auto& c : cases) {
    const auto file = dir / ("bad" + std::to_string(index++) + ".json");
    writeText(file, c.json);
    SCOPED_TRACE(c.json);
    expectInputError([&] { readManifest(file); }, {file.string(), c.expected});
  }
  expectInputError([&] { readManifest(dir / "missing.json"); }, {(dir / "missing.json").string(), "cannot open"});
}

// Issue 18: repeated sequence names are refused when the manifest is read, before any output
// named after them is written.
TEST(Manifest, RepeatedSequenceNamesAreRefusedWhole) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "dup.json", R"({"name": "d", "sensor": "s", "voxel_size": 0.3, "train": [],
    "test": [{"name": "a", "path": "x", "format": "kitti"}, {"name": "b", "path": "y", "format": "kitti"},
             {"name": "a", "path": "z", "format": "kitti"}]})");
  expectInputError([&] { readManifest(dir / "dup.json"); }, {"dup.json", "test[2].name", "\"a\"", "test[0]"});
}

// Issue 18: a manifest that is a folder gave exit 1 "basic_filebuf::underflow".
TEST(Manifest, AFolderIsRefusedByName) {
  const auto dir = lightloc::test::makeTempDir();
  std::filesystem::create_directories(dir / "m.json");
  expectInputError([&] { readManifest(dir / "m.json"); }, {"m.json", "is a folder"});
}

// Issue 18: garbage bytes in a manifest reached messages raw; they are escaped and cut.
TEST(Manifest, GarbageKeysAreQuotedEscapedAndCut) {
  const auto dir = lightloc::test::makeTempDir();
  writeText(dir / "g.json",
            "{\"name\": \"n\", \"sensor\": \"x\", \"voxel_size\": 0.25, \"train\": [], \"test\": [],"
            " \"\\u001b[31m" +
                std::string(100, 'k') + "\": 1}");
  try {
    readManifest(dir / "g.json");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("unknown field \"\\x1b[31mkkk"), std::string::npos) << m;
    EXPECT_EQ(m.find('\x1b'), std::string::npos) << "raw escape byte in: " << m;
    EXPECT_EQ(m.find(std::string(50, 'k')), std::string::npos) << "not cut: " << m;
  }
}

TEST(Manifest, ShippedBalmManifestSplitsTheSample) {
  const Manifest m = readManifest(std::filesystem::path(LIGHTLOC_SOURCE_DIR) / "data" / "balm.json");
  ASSERT_EQ(m.train.size(), 1u);
  ASSERT_EQ(m.test.size(), 1u);
  EXPECT_EQ(m.train[0].path,
            (std::filesystem::path(LIGHTLOC_SOURCE_DIR).parent_path() / "shared/data/balm-realworld-ouster")
                .lexically_normal());
  EXPECT_EQ(m.train[0].first_frame, 0u);
  EXPECT_EQ(m.train[0].last_frame, 119u);
  EXPECT_EQ(m.test[0].first_frame, 120u);
  EXPECT_EQ(m.test[0].last_frame, 176u);
}

}  // namespace
}  // namespace lightloc::data
