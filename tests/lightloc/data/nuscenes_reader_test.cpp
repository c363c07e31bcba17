// nuScenes: LIDAR_TOP key frames of one scene posed by ego_pose * calibrated_sensor.
#include "lightloc/data/sequence.h"

#include "tests/lightloc/data/fixtures.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::data {
namespace {

using nlohmann::json;
using test::expectInputError;

void writeJson(const std::filesystem::path& file, const json& j) { test::writeText(file, j.dump()); }

// Two scenes; scene-0061 has two LIDAR_TOP key frames (written out of time order), one sweep and a camera image.
std::filesystem::path writeNuscenes() {
  const auto root = lightloc::test::makeTempDir();
  const auto v = root / "v1.0-mini";
  const double h = std::sqrt(0.5);
  writeJson(v / "scene.json",
            json::array({{{"token", "sc1"}, {"name", "scene-0061"}}, {{"token", "sc2"}, {"name", "scene-0103"}}}));
  writeJson(v / "sample.json", json::array({{{"token", "s1"}, {"scene_token", "sc1"}, {"timestamp", 100}},
                                            {{"token", "s2"}, {"scene_token", "sc1"}, {"timestamp", 200}},
                                            {{"token", "s3"}, {"scene_token", "sc2"}, {"timestamp", 300}}}));
  writeJson(v / "sensor.json", json::array({{{"token", "lt"}, {"channel", "LIDAR_TOP"}, {"modality", "lidar"}},
                                            {{"token", "cf"}, {"channel", "CAM_FRONT"}, {"modality", "camera"}}}));
  // Lidar 1.8 m up, turned 90 deg about z (w, x, y, z quaternion).
  writeJson(v / "calibrated_sensor.json",
            json::array(
                {{{"token", "c1"}, {"sensor_token", "lt"}, {"translation", {0.9, 0, 1.8}}, {"rotation", {h, 0, 0, h}}},
                 {{"token", "c2"}, {"sensor_token", "cf"}, {"translation", {0, 0, 0}}, {"rotation", {1, 0, 0, 0}}}}));
  writeJson(v / "ego_pose.json",
            json::array(
                {{{"token", "e1"}, {"timestamp", 100}, {"translation", {411.3, 1180.8, 0}}, {"rotation", {1, 0, 0, 0}}},
                 {{"token", "e2"}, {"timestamp", 200}, {"translation", {412.3, 1180.8, 0}}, {"rotation", {0, 0, 0, 1}}},
                 {{"token", "e3"}, {"timestamp", 150}, {"translation", {0, 0, 0}}, {"rotation", {1, 0, 0, 0}}}}));
  auto row = [](const char* token, const char* sample, const char* ego, const char* calib, long long t, bool key,
                const std::string& file) {
    return json{{"token", token}, {"sample_token", sample}, {"ego_pose_token", ego}, {"calibrated_sensor_token", calib},
                {"timestamp", t}, {"is_key_frame", key},    {"filename", file}};
  };
  writeJson(v / "sample_data.json",
            json::array({row("d2", "s2", "e2", "c1", 200, true, "samples/LIDAR_TOP/b.pcd.bin"),
                         row("d1", "s1", "e1", "c1", 100, true, "samples/LIDAR_TOP/a.pcd.bin"),
                         row("d3", "s2", "e3", "c1", 150, false, "sweeps/LIDAR_TOP/c.pcd.bin"),
                         row("d4", "s1", "e1", "c2", 100, true, "samples/CAM_FRONT/a.jpg"),
                         row("d5", "s3", "e1", "c1", 300, true, "samples/LIDAR_TOP/other.pcd.bin")}));
  for (const char* f : {"samples/LIDAR_TOP/a.pcd.bin", "samples/LIDAR_TOP/b.pcd.bin", "sweeps/LIDAR_TOP/c.pcd.bin"}) {
    test::writeFloats(root / f, {1, 2, 3, 4, 0});
  }
  return root;
}

SequenceSpec nuscenesSpec(const std::filesystem::path& root) {
  SequenceSpec spec;
  spec.name = "scene-0061";
  spec.path = root;
  spec.format = "nuscenes";
  spec.options = {{"scene", "scene-0061"}};
  return spec;
}

TEST(NuscenesReader, KeyFramesOfTheSceneChainEgoAndSensorPoses) {
  const auto root = writeNuscenes();
  const Sequence seq = openSequence(nuscenesSpec(root));
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_EQ(seq.frame(0).file, root / "samples/LIDAR_TOP/a.pcd.bin");
  EXPECT_DOUBLE_EQ(seq.frame(1).timestamp, 200e-6);
  // Frame 0: ego at (411.3, 1180.8, 0) unrotated; sensor at (0.9, 0, 1.8) turned 90 deg.
  EXPECT_LT((seq.frame(0).sensor_to_world.translation() - Eigen::Vector3d(412.2, 1180.8, 1.8)).norm(), 1e-9);
  EXPECT_LT((seq.frame(0).sensor_to_world.linear() - test::eulerZyx(0, 0, M_PI / 2)).norm(), 1e-9);
  // Frame 1: ego turned 180 deg about z, so the sensor offset flips to (-0.9, 0) and the sensor faces -90 deg.
  EXPECT_LT((seq.frame(1).sensor_to_world.translation() - Eigen::Vector3d(411.4, 1180.8, 1.8)).norm(), 1e-9);
  EXPECT_LT((seq.frame(1).sensor_to_world.linear() - test::eulerZyx(0, 0, -M_PI / 2)).norm(), 1e-9);
  EXPECT_EQ(seq.loadPoints(0).points[0], Eigen::Vector4f(1, 2, 3, 4));

  SequenceSpec sweeps = nuscenesSpec(root);
  sweeps.options["key_frames_only"] = false;
  const Sequence all = openSequence(sweeps);
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all.frame(1).file.filename(), "c.pcd.bin");
}

TEST(NuscenesReader, BadTablesNameTheFile) {
  const auto root = writeNuscenes();
  SequenceSpec spec = nuscenesSpec(root);
  spec.options["scene"] = "scene-9999";
  expectInputError([&] { openSequence(spec); }, {"scene.json", "no scene named \"scene-9999\""});
  spec.options.erase("scene");
  expectInputError([&] { openSequence(spec); }, {"options.scene", "missing"});
  spec = nuscenesSpec(root);
  writeJson(root / "v1.0-mini" / "ego_pose.json",
            json::array({{{"token", "e1"}, {"translation", {0, 0, 0}}, {"rotation", {1, 0, 0, 0}}}}));
  expectInputError([&] { openSequence(spec); }, {"b.pcd.bin", "has no pose", "ego_pose.json"});
  writeJson(root / "v1.0-mini" / "ego_pose.json", json::array({{{"token", "e2"}, {"translation", {0, 0}}}}));
  expectInputError([&] { openSequence(spec); }, {"ego_pose.json: [0].translation", "3 numbers"});
  writeJson(root / "v1.0-mini" / "sample_data.json", json::array({{{"token", "d1"}}}));
  expectInputError([&] { openSequence(spec); }, {"sample_data.json: [0].sample_token", "missing"});
  std::filesystem::remove(root / "v1.0-mini" / "sensor.json");
  expectInputError([&] { openSequence(spec); }, {"sensor.json", "cannot open"});
}

}  // namespace
}  // namespace lightloc::data
