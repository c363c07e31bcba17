// A model that localizes: a small simulated street trained end to end with the scene memory
// (frozen He-initialised encoder fed occupancy, SCG, memory of the cached descriptors), then every
// test-drive frame localized through the real Localizer. It must beat its own class-centre
// baseline by 3x in mean position error with <= 5 deg mean orientation error, and the same model
// with its descriptors zeroed must fail that bound (so the test can fail). Refinement on the
// model's scene map must make the poses more accurate than the solver's alone.
#include "lightloc/localize/baselines.h"
#include "lightloc/localize/localizer.h"
#include "lightloc/localize/metrics.h"
#include "lightloc/train/scene_training.h"

#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/simulation.h"
#include "ops/tensor/tensor_file.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gtest/gtest.h>

namespace lightloc::train {
namespace {

using test::GpuTest;

struct Scores {
  double model_position = 0.0, model_orientation = 0.0, class_centre_position = 0.0;
  std::size_t failures = 0, frames = 0;
};

class SceneMemoryTrainingTest : public GpuTest {
 protected:
  static const data::Manifest& manifest() {
    static const data::Manifest m = [] {
      const auto dir = test::makeTempDir();
      nlohmann::json scene = test::testSceneJson(dir);
      scene["stretch"] = {{"start_m", 20.0}, {"length_m", 120.0}};
      scene["drives"][0]["frame_spacing_m"] = 2.0;
      scene["drives"][1]["frame_spacing_m"] = 6.0;
      scene["sensor"]["range_max_m"] = 40.0;
      const data::sim::Simulation sim(test::loadTestScene(dir, scene), {});
      return data::readManifest(data::sim::writeKittiDataset(sim, dir / "data", {}).manifest);
    }();
    return m;
  }

  // Localizes every test frame with `model_file`, scoring it and the class-centre baseline.
  Scores score(const std::filesystem::path& model_file, bool refine = true) {
    localize::LocalizerOptions options;
    options.refine.enabled = refine;
    localize::Localizer localizer(context(), model_file, options);
    std::vector<Eigen::Isometry3d> training_poses;
    for (const data::Sequence& s : data::openSequences(manifest().train))
      for (const data::FrameInfo& f : s.frames()) training_poses.push_back(f.sensor_to_world);
    const localize::BaselineReference baseline =
        localize::makeBaselineReference(localizer.model().mean, localizer.model().centres, training_poses);
    Scores s;
    for (const data::Sequence& sequence : data::openSequences(manifest().test)) {
      for (std::size_t i = 0; i < sequence.size(); ++i) {
        const Eigen::Isometry3d& truth = sequence.frame(i).sensor_to_world;
        const localize::LocalizationResult r = localizer.localize(sequence.loadPoints(i).points);
        ++s.frames;
        s.class_centre_position +=
            localize::poseError(truth, localize::classCentrePose(baseline, r.predicted_class)).position_m;
        if (!r.ok()) {
          ++s.failures;
          continue;
        }
        const localize::PoseError e = localize::poseError(truth, r.sensor_to_world);
        s.model_position += e.position_m;
        s.model_orientation += e.orientation_deg;
      }
    }
    const double posed = double(s.frames - s.failures);
    s.class_centre_position /= double(s.frames);
    if (posed > 0) {
      s.model_position /= posed;
      s.model_orientation /= posed;
    }
    return s;
  }

  // A failed frame counts as far off: the bound is on all frames.
  static bool meetsBound(const Scores& s) {
    return s.failures * 10 <= s.frames && 3.0 * s.model_position <= s.class_centre_position &&
           s.model_orientation <= 5.0;
  }
};

TEST_F(SceneMemoryTrainingTest, LocalizesThreeTimesBetterThanTheClassCentreAndFailsWithoutDescriptors) {
  const auto dir = test::makeTempDir();
  SceneTrainingConfig c;
  c.encoder_config.conv_planes = {16, 32, 64, 128, 128, 128, 128, 256, 256};
  c.encoder_config.init = model::EncoderInit::kHeNormal;
  c.encoder_config.seed = 3;
  c.encoder_input = model::EncoderInput::kOccupancy;
  c.calibration_frames = 8;
  c.classes = 4;
  c.regressor = model::RegressorKind::kMemory;
  c.features.passes = 1;
  c.features.scr_passes = 1;
  c.features.max_voxels_per_frame = 256;
  c.scg.epochs = 20;
  c.scg.batch = 8;
  c.map_voxel_m = 0.5;
  c.output = dir / "memory.llt";
  const SceneTrainingSummary summary = trainScene(context(), manifest(), c, {});
  ASSERT_TRUE(summary.finished);
  EXPECT_TRUE(summary.log.at("scr").empty()) << "the memory needs no SCR steps";
  EXPECT_GT(summary.log.at("memory").at("rows").get<uint64_t>(), 1000u);

  const Scores trained = score(c.output);
  std::printf("memory model: %.2f m / %.2f deg over %zu of %zu frames; class centre %.2f m\n", trained.model_position,
              trained.model_orientation, trained.frames - trained.failures, trained.frames,
              trained.class_centre_position);
  EXPECT_TRUE(meetsBound(trained)) << trained.model_position << " m, " << trained.model_orientation << " deg, "
                                   << trained.failures << " failures; class centre " << trained.class_centre_position;

  // The scene map sharpens the solver's pose: without it the same model is less accurate.
  EXPECT_GT(summary.log.at("map").at("points").get<uint64_t>(), 1000u);
  const Scores unrefined = score(c.output, false);
  std::printf("without refinement: %.2f m / %.2f deg\n", unrefined.model_position, unrefined.model_orientation);
  EXPECT_LT(trained.model_position, 0.8 * unrefined.model_position);
  EXPECT_LT(trained.model_orientation, 0.8 * unrefined.model_orientation);

  // The same model with every descriptor zero (stored and queried): one coordinate per class.
  auto model = model::LightLocModel::load(context(), c.output);
  model->encoder().scaleOutput(1e-30f);  // as good as zero (0 itself is refused)
  const uint64_t rows = model->memory.rows(), channels = model->memory.channels();
  std::vector<float> coordinates, zeros(rows * channels, 0.0f);
  std::vector<uint32_t> classes(rows);
  for (uint32_t k = 0; k < model->memory.classes(); ++k)
    for (uint64_t r = model->memory.classOffset(k); r < model->memory.classOffset(k + 1); ++r) classes[r] = k;
  coordinates = ops::readTensorFile(c.output).get("memory.coordinates").floats();
  model->memory = model::SceneMemory::build(channels, model->memory.classes(), zeros, coordinates, classes);
  model->save(dir / "zeroed.llt");
  const Scores zeroed = score(dir / "zeroed.llt");
  EXPECT_FALSE(meetsBound(zeroed)) << zeroed.model_position << " m, " << zeroed.model_orientation << " deg";
}

}  // namespace
}  // namespace lightloc::train
