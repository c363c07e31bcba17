// The phases of scene training called one by one (scene_training_phases.h): labels, voxel and
// model settings, the model's initialisation, the row classes of the SCR cache and the scene
// memory built from it, on a tiny simulated street and on hand-made positions.
#include "lightloc/train/scene_training_phases.h"

#include "base/error.h"
#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/simulation.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <cmath>
#include <set>

namespace lightloc::train {
namespace {

using test::GpuTest;

// A set of frames at hand-made positions (no sequences: only positions() and the mean are used).
TrainingSet setAt(const std::vector<Eigen::Vector3d>& positions) {
  TrainingSet set;
  for (const Eigen::Vector3d& p : positions) {
    TrainingFrame f;
    f.sensor_to_world.translation() = p;
    set.frames.push_back(f);
    set.mean += p / static_cast<double>(positions.size());
  }
  return set;
}

TEST(SceneTrainingPhases, ClustersTheTrainingPositionsAndRefusesTooFewFrames) {
  std::vector<Eigen::Vector3d> positions;
  for (int i = 0; i < 12; ++i) positions.emplace_back(i < 6 ? 0.0 + i * 0.1 : 100.0 + i * 0.1, 0.0, 0.0);
  const TrainingSet set = setAt(positions);
  SceneTrainingConfig config;
  config.classes = 2;
  const SceneClusters flat = clusterTrainingFrames(set, config, "scene.json");
  ASSERT_EQ(flat.clusters.labels.size(), 12u);
  EXPECT_FALSE(flat.hierarchical);
  EXPECT_NE(flat.clusters.labels[0], flat.clusters.labels[11]);  // the two groups 100 m apart
  for (int i = 1; i < 6; ++i) EXPECT_EQ(flat.clusters.labels[i], flat.clusters.labels[0]);
  EXPECT_NE(flat.summary.find("2 clusters of 12 training frames"), std::string::npos) << flat.summary;

  config.hierarchical_k2 = 3;
  const SceneClusters two_level = clusterTrainingFrames(set, config, "scene.json");
  EXPECT_TRUE(two_level.hierarchical);
  EXPECT_EQ(two_level.fine.centres.rows(), 6);
  EXPECT_EQ(two_level.clusters.labels, two_level.fine.level1_labels);

  config.class_guidance = false;
  EXPECT_THROW(clusterTrainingFrames(set, config, "scene.json"), InputError);
  config = {};
  config.classes = 13;
  try {
    clusterTrainingFrames(set, config, "scene.json");
    FAIL() << "13 classes of 12 frames were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene.json: 12 training frames for 13 classes"), std::string::npos)
        << e.what();
  }
}

TEST(SceneTrainingPhases, TheCoordinateUnitIsTheRmsDistanceOfThePositionsRoundedUp) {
  // Positions at +-9.5 m from their mean: RMS 9.5 m -> a 10 m unit.
  const TrainingSet set = setAt({{-9.5, 0, 0}, {9.5, 0, 0}, {0, 9.5, 0}, {0, -9.5, 0}});
  SceneTrainingConfig config;
  config.classes = 2;
  const model::EncoderConfig encoder;
  const model::ModelConfig mc = sceneModelConfig(config, encoder, model::VoxelConfig{}, set);
  EXPECT_FLOAT_EQ(mc.coordinate_scale, 10.0f);
  EXPECT_FALSE(mc.hierarchy.has_value());
  config.coordinate_scale = 1.0f;
  config.hierarchical_k2 = 4;
  const model::ModelConfig released = sceneModelConfig(config, encoder, model::VoxelConfig{}, set);
  EXPECT_FLOAT_EQ(released.coordinate_scale, 1.0f);
  ASSERT_TRUE(released.hierarchy.has_value());
  EXPECT_EQ(released.hierarchy->classes, 4u);
  // Positions within a metre still get a 1 m unit (never a unit that blows the targets up).
  EXPECT_FLOAT_EQ(
      sceneModelConfig({}, encoder, model::VoxelConfig{}, setAt({{0.1, 0, 0}, {-0.1, 0, 0}})).coordinate_scale, 1.0f);
}

TEST(SceneTrainingPhases, VoxelSettingsComeFromTheConfigElseTheManifest) {
  SceneTrainingConfig config;
  EXPECT_FLOAT_EQ(sceneVoxelConfig(config, 0.4).voxel_size, 0.4f);
  config.voxel_size = 0.25f;
  config.encoder_input = model::EncoderInput::kOccupancy;
  const model::VoxelConfig v = sceneVoxelConfig(config, 0.4);
  EXPECT_FLOAT_EQ(v.voxel_size, 0.25f);
  EXPECT_EQ(v.input, model::EncoderInput::kOccupancy);
  config.encoder_config.conv_planes = {4, 6, 8, 12, 12, 12, 12, 16, 16};
  EXPECT_EQ(sceneEncoderConfig(config).conv_planes, config.encoder_config.conv_planes);
}

class SceneTrainingPhasesGpuTest : public GpuTest {
 protected:
  static const data::Manifest& manifest() {
    static const data::Manifest m = [] {
      const auto dir = test::makeTempDir();
      nlohmann::json scene = test::testSceneJson(dir);
      scene["stretch"] = {{"start_m", 20.0}, {"length_m", 120.0}};
      scene["drives"][0]["frame_spacing_m"] = 12.0;
      scene["sensor"]["range_max_m"] = 30.0;
      data::sim::SimulationOptions options;
      options.max_frames = 10;
      const data::sim::Simulation sim(test::loadTestScene(dir, scene), options);
      return data::readManifest(data::sim::writeKittiDataset(sim, dir / "data", {}).manifest);
    }();
    return m;
  }
};

TEST_F(SceneTrainingPhasesGpuTest, TheMemoryStoresEveryCachedRowUnderItsFramesClass) {
  SceneTrainingConfig config;
  config.encoder_config.conv_planes = {4, 6, 8, 12, 12, 12, 12, 16, 16};
  config.encoder_config.seed = 3;
  config.classes = 3;
  config.calibration_frames = 4;
  config.regressor = model::RegressorKind::kMemory;
  config.features.passes = 1;
  config.features.scr_passes = 1;
  config.features.max_voxels_per_frame = 32;
  config.features.augment.enabled = false;

  const TrainingSet set = TrainingSet::fromManifest(manifest());
  const SceneClusters labels = clusterTrainingFrames(set, config, "tiny street");
  const model::VoxelConfig voxels = sceneVoxelConfig(config, manifest().voxel_size);
  const model::ModelConfig mc = sceneModelConfig(config, sceneEncoderConfig(config), voxels, set);
  config.features.coordinate_scale = mc.coordinate_scale;
  model::LightLocModel model(context(), mc);
  const std::string line = initialiseSceneModel(context(), model, config, set, voxels, labels);
  EXPECT_NE(line.find("scaled to 1"), std::string::npos) << line;  // a fresh encoder was calibrated
  EXPECT_TRUE(model.mean.isApprox(set.mean));
  for (uint32_t c = 0; c < config.classes; ++c)
    EXPECT_TRUE(model.centres[c].isApprox(labels.clusters.centres.row(c).transpose()));

  const TrainingFeatures features = encodeTrainingFeatures(context(), model.encoder(), set, voxels, config.features);
  const std::vector<uint32_t> row_class = cachedRowClasses(features, labels, true);
  ASSERT_EQ(row_class.size(), features.descriptors->rows());
  ASSERT_GT(row_class.size(), 0u);
  for (const CachedFrame& entry : features.cached) {
    for (uint64_t r = 0; r < entry.rows; ++r) {
      ASSERT_EQ(row_class[entry.first_row + r], static_cast<uint32_t>(labels.clusters.labels[entry.frame]));
    }
  }
  const std::vector<uint32_t> unguided = cachedRowClasses(features, labels, false);
  EXPECT_EQ(std::set<uint32_t>(unguided.begin(), unguided.end()), std::set<uint32_t>{0u});

  const nlohmann::json log = buildSceneMemory(model, features, row_class, config);
  EXPECT_EQ(model.memory.rows(), features.descriptors->rows());
  EXPECT_EQ(log.at("rows").get<uint64_t>(), model.memory.rows());
  for (uint32_t c = 0; c < config.classes; ++c) {
    const uint64_t stored = model.memory.classOffset(c + 1) - model.memory.classOffset(c);
    const uint64_t expected = static_cast<uint64_t>(std::count(row_class.begin(), row_class.end(), c));
    EXPECT_EQ(stored, expected) << "class " << c;
  }
}

}  // namespace
}  // namespace lightloc::train
