// What a survey says about its drives: an implausible up axis is named with its fix, a drive
// covering little of the stretch is warned about, a test drive of a few frames is refused.
#include "base/error.h"
#include "lightloc/sim/simulation.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <sstream>

namespace lightloc::data::sim {
namespace {

bool anyContains(const std::vector<std::string>& lines, const std::string& a, const std::string& b) {
  for (const std::string& line : lines) {
    if (line.find(a) != std::string::npos && line.find(b) != std::string::npos) return true;
  }
  return false;
}

// Rewrites the z-up test route as KITTI camera poses (x right, y down, z forward).
std::string writeCameraFrameRoute(const std::filesystem::path& dir) {
  std::ifstream in(test::writeTestRoute(dir));
  std::ofstream out(dir / "camera.txt");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    double v[12];
    for (double& x : v) row >> x;
    char text[256];
    std::snprintf(text, sizeof(text), "1 0 0 %.6f 0 1 0 %.6f 0 0 1 %.6f\n", -v[7], -v[11], v[3]);
    out << text;
  }
  return "camera.txt";
}

TEST(SimChecks, CameraFrameKittiRouteNeedsMinusY) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  const std::string camera = writeCameraFrameRoute(dir);
  for (auto& drive : scene["drives"]) drive["route"]["file"] = camera;
  // Read as z-up, forward becomes height: the warning names the field and the fix.
  const Simulation as_z_up(test::loadTestScene(dir, scene), SimulationOptions{});
  EXPECT_TRUE(anyContains(as_z_up.warnings(), "drives[0].route.up_axis", "\"up_axis\": \"-y\""));

  for (auto& drive : scene["drives"]) drive["route"]["up_axis"] = "-y";
  const Simulation as_camera(test::loadTestScene(dir, scene), SimulationOptions{});
  EXPECT_TRUE(as_camera.warnings().empty());
  EXPECT_NEAR(static_cast<double>(as_camera.drives()[0].frames.size()), 31.0, 1.0);
  EXPECT_NEAR(static_cast<double>(as_camera.drives()[1].frames.size()), 21.0, 1.0);
}

TEST(SimChecks, OneFrameTestDriveIsRefusedUnlessAskedFor) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  scene["drives"][1]["frame_spacing_m"] = 60.0;  // one frame on the 60 m stretch
  const SceneConfig config = test::loadTestScene(dir, scene);
  try {
    const Simulation simulation(config, SimulationOptions{});
    FAIL() << "a one-frame test drive was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("drives[1]: test drive \"drive2\" has only 1 frames"), std::string::npos)
        << e.what();
  }
  SimulationOptions few;
  few.max_frames = 1;  // --frames 1
  EXPECT_EQ(Simulation(config, few).drives()[1].frames.size(), 1u);
}

TEST(SimChecks, DriveCoveringUnderHalfTheStretchWarns) {
  const auto dir = test::makeTempDir();
  nlohmann::json scene = test::testSceneJson(dir);
  // Drive 2's route ends 20 m into the 60 m stretch.
  std::ifstream in(test::writeTestRoute(dir));
  std::ofstream out(dir / "short.txt");
  std::string line;
  for (int i = 0; i <= 100 && std::getline(in, line); ++i) out << line << "\n";
  out.close();
  scene["drives"][1]["route"]["file"] = "short.txt";
  scene["drives"][1]["frame_spacing_m"] = 1.0;
  const Simulation simulation(test::loadTestScene(dir, scene), SimulationOptions{});
  EXPECT_LT(simulation.coveredFraction(1), 0.5);
  EXPECT_NEAR(simulation.coveredFraction(0), 1.0, 0.05);
  EXPECT_TRUE(anyContains(simulation.warnings(), "drives[1]: drive \"drive2\" covers only", "% of the stretch"));
  EXPECT_EQ(simulation.warnings().size(), 1u);
}

}  // namespace
}  // namespace lightloc::data::sim
