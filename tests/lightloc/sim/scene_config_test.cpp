// Scene JSON and route files: bad input is an InputError naming the file and the field.
#include "lightloc/sim/scene_config.h"
#include "base/error.h"
#include "lightloc/sim/simulation.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/test_paths.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

namespace lightloc::data::sim {
namespace {

using ::testing::AllOf;
using ::testing::HasSubstr;

// The message of the InputError that loading `scene` (written into `dir`) throws.
std::string loadError(const std::filesystem::path& dir, const nlohmann::json& scene) {
  try {
    test::loadTestScene(dir, scene);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for " << scene.dump();
  return "";
}

TEST(SimSceneConfig, ValidSceneLoadsWithResolvedRoutes) {
  const auto dir = test::makeTempDir();
  const SceneConfig scene = test::loadTestScene(dir, test::testSceneJson(dir));
  ASSERT_EQ(scene.drives.size(), 2u);
  EXPECT_EQ(scene.drives[0].route.file, dir / "route.txt");
  EXPECT_EQ(scene.drives[1].role, "test");
  EXPECT_DOUBLE_EQ(scene.drives[1].lateral_offset_m, 0.8);
  EXPECT_EQ(scene.seed, 7u);
  EXPECT_DOUBLE_EQ(*scene.sensor.range_max_m, 60.0);
}

TEST(SimSceneConfig, MissingRouteFileNamesSceneFileAndField) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  scene["drives"][1]["route"]["file"] = "no_such_route.txt";
  EXPECT_THAT(loadError(dir, scene), AllOf(HasSubstr((dir / "scene.json").string()), HasSubstr("drives[1].route.file"),
                                           HasSubstr("no_such_route.txt")));
}

TEST(SimSceneConfig, BadFieldsNameTheField) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  scene["sensor"]["model"] = "hdl16";
  EXPECT_THAT(loadError(dir, scene), AllOf(HasSubstr("scene.json"), HasSubstr("sensor.model"), HasSubstr("hdl16")));

  scene = test::testSceneJson(dir);
  scene["drives"][0]["frame_spacing_m"] = "two";
  EXPECT_THAT(loadError(dir, scene), HasSubstr("drives[0].frame_spacing_m: must be a number"));

  scene = test::testSceneJson(dir);
  scene["density"]["trees_per_km"] = 3;  // misspelt key
  EXPECT_THAT(loadError(dir, scene), AllOf(HasSubstr("density"), HasSubstr("trees_per_km")));

  scene = test::testSceneJson(dir);
  scene["sensor"]["rate_hz"] = 15;
  EXPECT_THAT(loadError(dir, scene), HasSubstr("sensor.rate_hz"));

  scene = test::testSceneJson(dir);
  scene.erase("drives");
  EXPECT_THAT(loadError(dir, scene), HasSubstr("scene.drives"));

  scene = test::testSceneJson(dir);
  scene["drives"][1]["name"] = "drive1";
  EXPECT_THAT(loadError(dir, scene), AllOf(HasSubstr("drives[1].name"), HasSubstr("used twice")));
}

TEST(SimSceneConfig, InvalidJsonNamesTheFile) {
  const auto dir = test::makeTempDir();
  std::ofstream(dir / "broken.json") << "{\"name\": ";
  try {
    loadSceneConfig(dir / "broken.json");
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr((dir / "broken.json").string()));
  }
}

TEST(SimSceneConfig, MalformedRouteRowNamesFileAndLine) {
  const auto dir = test::makeTempDir();
  const SceneConfig scene = test::loadTestScene(dir, test::testSceneJson(dir));
  std::ofstream(dir / "route.txt", std::ios::app) << "1 0 0 5 0 1 0 x 0 0 1 2\n";
  try {
    Simulation simulation(scene, {});
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr((dir / "route.txt").string()), HasSubstr("line 302")));
  }
}

TEST(SimSceneConfig, StretchBeyondTheRouteNamesTheField) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  scene["stretch"]["start_m"] = 5000.0;
  try {
    Simulation simulation(test::loadTestScene(dir, scene), {});
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), AllOf(HasSubstr("scene.json"), HasSubstr("stretch.start_m")));
  }
}

// The shipped default keeps the later demo small: ~1 km of Boreas, 300-500 training frames and
// 150-250 test frames.
TEST(SimSceneConfig, ShippedDefaultScenePlansDemoSizedDrives) {
  const SceneConfig scene = loadSceneConfig(defaultScenePath());
  const Simulation simulation(scene, {});
  ASSERT_EQ(simulation.drives().size(), 2u);
  EXPECT_EQ(simulation.drives()[0].config.role, "train");
  EXPECT_EQ(simulation.drives()[1].config.role, "test");
  const size_t train = simulation.drives()[0].frames.size(), test_frames = simulation.drives()[1].frames.size();
  EXPECT_GE(train, 300u);
  EXPECT_LE(train, 500u);
  EXPECT_GE(test_frames, 150u);
  EXPECT_LE(test_frames, 250u);
  // The route is UTM-sized; the simulation frame is centred on the stretch.
  EXPECT_GT(simulation.origin().x(), 600000.0);
  for (const auto& drive : simulation.drives()) {
    for (const auto& frame : drive.frames) EXPECT_LT(frame.sensor_to_world.translation().head<2>().norm(), 1000.0);
  }
}

}  // namespace
}  // namespace lightloc::data::sim
