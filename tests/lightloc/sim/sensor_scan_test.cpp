// Sensor models and single scans: beam tables, determinism, and physically plausible returns.
#include "base/error.h"
#include "lightloc/sim/sensor_model.h"
#include "lightloc/sim/simulation.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace lightloc::data::sim {
namespace {

SensorModel model(const std::string& name, int rate) {
  SensorConfig config;
  config.model = name;
  config.rate_hz = rate;
  return makeSensorModel(config);
}

TEST(SimSensorModel, BeamTablesMatchTheDataSheets) {
  const SensorModel hdl32 = model("hdl32", 10);
  ASSERT_EQ(hdl32.elevations_deg.size(), 32u);
  EXPECT_NEAR(hdl32.elevations_deg.front(), -30.67, 1e-9);
  EXPECT_NEAR(hdl32.elevations_deg.back(), 10.67, 1e-9);
  EXPECT_NEAR(hdl32.elevations_deg[1] - hdl32.elevations_deg[0], 4.0 / 3.0, 1e-3);
  EXPECT_EQ(model("hdl32", 20).azimuth_steps * 2, hdl32.azimuth_steps);  // a faster spin halves the columns

  const SensorModel hdl64 = model("hdl64", 10);
  ASSERT_EQ(hdl64.elevations_deg.size(), 64u);
  EXPECT_NEAR(hdl64.elevations_deg.front(), -24.33, 1e-9);
  EXPECT_NEAR(hdl64.elevations_deg.back(), 2.0, 1e-9);
  EXPECT_TRUE(std::is_sorted(hdl64.elevations_deg.begin(), hdl64.elevations_deg.end()));

  const SensorModel os0 = model("os0-64", 20);
  ASSERT_EQ(os0.elevations_deg.size(), 64u);
  EXPECT_NEAR(os0.elevations_deg.front(), -45.0, 1e-9);
  EXPECT_NEAR(os0.elevations_deg.back(), 45.0, 1e-9);
  EXPECT_LT(os0.range_max_m, hdl32.range_max_m);

  EXPECT_THROW(model("hdl16", 10), InputError);
  EXPECT_THROW(model("hdl32", 15), InputError);
}

class SimScanTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::makeTempDir();
    scene_json_ = test::testSceneJson(dir_);
  }
  std::vector<float> scanOnce(const nlohmann::json& scene, size_t drive, size_t frame, int threads) {
    SimulationOptions options;
    options.threads = threads;
    const Simulation simulation(test::loadTestScene(dir_, scene), options);
    const DriveScanner scanner(simulation, drive);
    return scanner.scan(frame);
  }
  std::filesystem::path dir_;
  nlohmann::json scene_json_;
};

TEST_F(SimScanTest, SameSeedGivesIdenticalBytesAnyThreadCount) {
  const std::vector<float> a = scanOnce(scene_json_, 1, 4, 2);
  const std::vector<float> b = scanOnce(scene_json_, 1, 4, 2);
  const std::vector<float> c = scanOnce(scene_json_, 1, 4, 1);
  ASSERT_FALSE(a.empty());
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * sizeof(float)));
  ASSERT_EQ(a.size(), c.size());
  EXPECT_EQ(0, std::memcmp(a.data(), c.data(), a.size() * sizeof(float)));
}

TEST_F(SimScanTest, DifferentSeedGivesDifferentScan) {
  const std::vector<float> a = scanOnce(scene_json_, 0, 2, 2);
  nlohmann::json other = scene_json_;
  other["seed"] = 8;
  const std::vector<float> b = scanOnce(other, 0, 2, 2);
  EXPECT_TRUE(a.size() != b.size() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) != 0);
}

TEST_F(SimScanTest, ReturnsArePlausibleForTheSensor) {
  const Simulation simulation(test::loadTestScene(dir_, scene_json_), {});
  const SensorModel& sensor = simulation.sensor();
  const DriveScanner scanner(simulation, 0);
  const std::vector<float> scan = scanner.scan(5);
  const size_t count = scan.size() / 4;
  // 32 x 1085 rays; the upper beams see sky between the buildings.
  EXPECT_GE(count, 12000u);
  EXPECT_LE(count, 32000u);
  size_t on_ground = 0;
  std::vector<size_t> open_view(12, 0);  // returns beyond 4 m per 30 deg sector
  for (size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d p(scan[4 * i], scan[4 * i + 1], scan[4 * i + 2]);
    const double range = p.norm();
    ASSERT_GE(range, sensor.range_min_m - 4 * sensor.range_noise_m);
    ASSERT_LE(range, sensor.range_max_m);
    const double elevation = std::atan2(p.z(), p.head<2>().norm()) * 180.0 / M_PI;
    double nearest = 1e9;
    for (double beam : sensor.elevations_deg) nearest = std::min(nearest, std::abs(beam - elevation));
    ASSERT_LT(nearest, 0.01) << "point " << i << " at elevation " << elevation << " deg is on no beam";
    ASSERT_GE(scan[4 * i + 3], 0.0f);
    ASSERT_LE(scan[4 * i + 3], 1.0f);
    // Nothing lies deeper than the road below the sensor (flat test street, 1 % climb, 0.25 m relief).
    ASSERT_GT(p.z(), -simulation.scene().sensor.height_m - 1.0);
    if (std::abs(p.z() + simulation.scene().sensor.height_m) < 0.3 && p.head<2>().norm() < 30.0) ++on_ground;
    if (p.head<2>().norm() > 4.0) ++open_view[static_cast<size_t>((std::atan2(p.y(), p.x()) + M_PI) / (M_PI / 6)) % 12];
  }
  // The lower beams land on the road: a good share of the returns lie ~1.9 m below the sensor.
  EXPECT_GT(on_ground, count / 5);
  // Nothing stands right next to the sensor: every direction sees the street around it.
  for (size_t sector = 0; sector < open_view.size(); ++sector) EXPECT_GT(open_view[sector], 300u) << sector;
}

}  // namespace
}  // namespace lightloc::data::sim
