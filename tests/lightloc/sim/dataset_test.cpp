// The written dataset loads back through the data layer (manifest + KITTI reader) unchanged.
#include "lightloc/data/manifest.h"
#include "lightloc/data/sequence.h"
#include "lightloc/sim/dataset_writer.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstring>
#include <fstream>
#include <iterator>

namespace lightloc::data::sim {
namespace {

std::string fileBytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(SimDataset, WrittenDatasetReadsBackThroughTheDataLayer) {
  const auto dir = test::makeTempDir();
  SimulationOptions options;
  options.max_frames = 4;
  const Simulation simulation(test::loadTestScene(dir, test::testSceneJson(dir)), options);
  size_t last_done = 0;
  const SurveySummary summary = writeKittiDataset(simulation, dir / "out", [&](const SurveyProgress& p) {
    EXPECT_EQ(p.frames_done, last_done + 1);
    EXPECT_EQ(p.frames_total, 8u);
    last_done = p.frames_done;
  });
  EXPECT_EQ(summary.frames, 8u);
  EXPECT_GT(summary.framesPerSecond(), 0.0);

  const Manifest manifest = readManifest(dir / "out" / "manifest.json");
  EXPECT_EQ(manifest.name, "test-street");
  EXPECT_EQ(manifest.sensor, "hdl32");
  EXPECT_DOUBLE_EQ(manifest.voxel_size, 0.25);
  ASSERT_EQ(manifest.train.size(), 1u);
  ASSERT_EQ(manifest.test.size(), 1u);
  EXPECT_EQ(manifest.train[0].name, "drive1");
  EXPECT_EQ(manifest.test[0].name, "drive2");

  const DriveScanner scanner(simulation, 1);
  const Sequence test_drive = openSequence(manifest.test[0]);
  ASSERT_EQ(test_drive.size(), 4u);
  for (size_t i = 0; i < test_drive.size(); ++i) {
    const Eigen::Isometry3d expected = simulation.routeFramePose(1, i);
    // Poses keep the route's own (UTM-sized) frame to the micrometre.
    EXPECT_GT(test_drive.frame(i).sensor_to_world.translation().x(), test::kTestRouteOffset.x());
    EXPECT_LT((test_drive.frame(i).sensor_to_world.translation() - expected.translation()).norm(), 1e-6);
    EXPECT_LT((test_drive.frame(i).sensor_to_world.linear() - expected.linear()).norm(), 1e-9);
    EXPECT_NEAR(test_drive.frame(i).timestamp, simulation.drives()[1].frames[i].time_s, 1e-6);
    const PointCloud cloud = test_drive.loadPoints(i);
    const std::vector<float> scan = scanner.scan(i);
    ASSERT_EQ(cloud.points.size() * 4, scan.size());
    EXPECT_EQ(0, std::memcmp(cloud.points.data(), scan.data(), scan.size() * sizeof(float)));
  }
  // The provenance says what each drive covers.
  const nlohmann::json provenance = nlohmann::json::parse(fileBytes(dir / "out" / "simulation.json"));
  ASSERT_EQ(provenance.at("drives").size(), 2u);
  EXPECT_EQ(provenance.at("drives")[1].at("frames"), 4u);
  EXPECT_DOUBLE_EQ(provenance.at("drives")[1].at("stations_m")[0].get<double>(),
                   simulation.drives()[1].frames[0].station_m);
  EXPECT_DOUBLE_EQ(provenance.at("drives")[1].at("stations_m")[1].get<double>(),
                   simulation.drives()[1].frames[3].station_m);
  EXPECT_NEAR(provenance.at("drives")[1].at("stretch_covered").get<double>(), 9.0 / 60.0, 0.02);
  EXPECT_TRUE(provenance.at("warnings").empty());  // cut by --frames on purpose: no warning
}

TEST(SimDataset, RewritingWithTheSameSeedGivesTheSameFiles) {
  const auto dir = test::makeTempDir();
  SimulationOptions options;
  options.max_frames = 2;
  const Simulation simulation(test::loadTestScene(dir, test::testSceneJson(dir)), options);
  writeKittiDataset(simulation, dir / "a", {});
  writeKittiDataset(simulation, dir / "b", {});
  for (const char* file :
       {"drive1/velodyne/000001.bin", "drive2/velodyne/000000.bin", "drive1/poses.txt", "drive2/times.txt"}) {
    const std::string a = fileBytes(dir / "a" / file);
    EXPECT_FALSE(a.empty()) << file;
    EXPECT_EQ(a, fileBytes(dir / "b" / file)) << file;
  }
}

}  // namespace
}  // namespace lightloc::data::sim
