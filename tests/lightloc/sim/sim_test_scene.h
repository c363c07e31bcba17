// Small scenes for the simulator tests: a 300 m gently curving route written as KITTI poses at a
// UTM-sized offset, driven twice, with a short stretch so that a world builds in well under a second.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/sim/scene_config.h"

#include <nlohmann/json.hpp>

#include <Eigen/Core>

#include <filesystem>

namespace lightloc::test {

// Where the test route lies: far from the origin, as UTM coordinates are.
inline const Eigen::Vector3d kTestRouteOffset(623000.0, 4848000.0, 150.0);

// Writes route.txt (KITTI 3x4 poses, z up, 1 m apart) into `dir`, 1.9 m above the road.
std::filesystem::path writeTestRoute(const std::filesystem::path& dir);

// The JSON of a two-drive scene over writeTestRoute's route: drive1 trains, drive2 (0.8 m to the
// left) tests; a 60 m stretch, an HDL-32E at 20 Hz with a 60 m range.
nlohmann::json testSceneJson(const std::filesystem::path& dir);

// Writes `scene` as scene.json into `dir` and loads it.
data::sim::SceneConfig loadTestScene(const std::filesystem::path& dir, const nlohmann::json& scene);

// The training tests' dataset, simulated into `dir`/data (KITTI layout): 240 m of street, a
// training frame every 12 m and a test frame every 20 m, a 40 m range, at most 20 frames per drive,
// frames far apart compared to a scan's extent (so that class guidance alone lowers the regression
// loss clearly). Deterministic: two calls give the same frames.
data::Manifest writeTrainingTestDataset(const std::filesystem::path& dir);

}  // namespace lightloc::test
