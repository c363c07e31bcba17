// Test scene files.
#include "tests/lightloc/sim/sim_test_scene.h"

#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/simulation.h"

#include <cmath>
#include <cstdio>
#include <fstream>

namespace lightloc::test {

std::filesystem::path writeTestRoute(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "route.txt";
  std::ofstream out(file);
  for (int i = 0; i <= 300; ++i) {
    // Straight for 100 m, then a bend of 150 m radius to the left.
    const double s = i;
    const double bend = std::max(0.0, s - 100.0);
    const double x = s <= 100.0 ? s : 100.0 + 150.0 * std::sin(bend / 150.0);
    const double y = s <= 100.0 ? 0.0 : 150.0 * (1.0 - std::cos(bend / 150.0));
    const double z = 1.9 + 0.01 * s;  // a 1 % climb
    const Eigen::Vector3d p = kTestRouteOffset + Eigen::Vector3d(x, y, z);
    char line[256];
    std::snprintf(line, sizeof(line), "1 0 0 %.6f 0 1 0 %.6f 0 0 1 %.6f\n", p.x(), p.y(), p.z());
    out << line;
  }
  return file;
}

nlohmann::json testSceneJson(const std::filesystem::path& dir) {
  const std::string route = writeTestRoute(dir).filename().string();
  nlohmann::json drive1 = {{"name", "drive1"},
                           {"role", "train"},
                           {"route", {{"file", route}, {"format", "kitti"}, {"height_m", 1.9}}},
                           {"frame_spacing_m", 2.0}};
  nlohmann::json drive2 = drive1;
  drive2["name"] = "drive2";
  drive2["role"] = "test";
  drive2["frame_spacing_m"] = 3.0;
  drive2["lateral_offset_m"] = 0.8;
  return {{"name", "test-street"},
          {"seed", 7},
          {"drives", {drive1, drive2}},
          {"stretch", {{"start_m", 80.0}, {"length_m", 60.0}}},
          {"street", {{"corridor_half_width_m", 40.0}}},
          {"density", {{"moving_cars_per_km", 40.0}, {"pedestrians_per_100m", 4.0}}},
          {"sensor", {{"model", "hdl32"}, {"rate_hz", 20}, {"range_max_m", 60.0}}}};
}

data::sim::SceneConfig loadTestScene(const std::filesystem::path& dir, const nlohmann::json& scene) {
  const std::filesystem::path file = dir / "scene.json";
  std::ofstream(file) << scene.dump(2);
  return data::sim::loadSceneConfig(file);
}

data::Manifest writeTrainingTestDataset(const std::filesystem::path& dir) {
  nlohmann::json scene = testSceneJson(dir);
  scene["stretch"] = {{"start_m", 20.0}, {"length_m", 240.0}};
  scene["drives"][0]["frame_spacing_m"] = 12.0;
  scene["drives"][1]["frame_spacing_m"] = 20.0;
  scene["sensor"]["range_max_m"] = 40.0;
  data::sim::SimulationOptions options;
  options.max_frames = 20;
  const data::sim::Simulation sim(loadTestScene(dir, scene), options);
  return data::readManifest(data::sim::writeKittiDataset(sim, dir / "data", {}).manifest);
}

}  // namespace lightloc::test
