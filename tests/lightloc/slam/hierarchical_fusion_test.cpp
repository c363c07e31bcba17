// The hierarchical classification end to end on a tiny simulated street: a small model with a
// level-2 head is trained on the first half of the training drive; its confidence c = p1 * p2 is
// high on the trained half and low on the untrained half, and fusing its fine centres with
// artificially drifting odometry (Kalman filter, Eq. 3-5, through localize::fuseSequence) removes
// most drift. The scans are the training drive's (the tiny random-encoder model does not yet
// generalise to the test drive 0.8 m beside it: measured fused error there is worse than the
// odometry's).
#include "lightloc/localize/localizer.h"
#include "lightloc/localize/sequence_fusion.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/simulation.h"
#include "lightloc/slam/kalman_fusion.h"
#include "lightloc/slam/trajectory_tools.h"
#include "lightloc/train/scene_training.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <fstream>

namespace lightloc::slam {
namespace {

using test::GpuTest;

constexpr size_t kTrainedFrames = 30;  // of the training drive's 60 frames (4 m apart)

class HierarchicalFusionTest : public GpuTest {
 protected:
  struct Fixture {
    std::filesystem::path model;
    data::Manifest full;  // both drives, all frames
    data::Manifest half;  // training drive cut to its first kTrainedFrames
    nlohmann::json training_log;
  };

  // Simulates the street, trains one tiny hierarchical model and shares it across the tests.
  const Fixture& fixture() {
    static const Fixture f = [this] {
      Fixture out;
      const auto dir = test::makeTempDir();
      nlohmann::json scene = test::testSceneJson(dir);
      scene["stretch"] = {{"start_m", 20.0}, {"length_m", 240.0}};
      scene["drives"][0]["frame_spacing_m"] = 4.0;
      scene["drives"][1]["frame_spacing_m"] = 4.0;
      scene["sensor"]["range_max_m"] = 40.0;
      data::sim::SimulationOptions options;
      options.max_frames = 60;
      const data::sim::Simulation sim(test::loadTestScene(dir, scene), options);
      const auto summary = data::sim::writeKittiDataset(sim, dir / "data", {});
      out.full = data::readManifest(summary.manifest);
      nlohmann::json j;
      std::ifstream(summary.manifest) >> j;
      j["train"][0]["last_frame"] = kTrainedFrames - 1;
      const auto half_file = summary.manifest.parent_path() / "half.json";
      std::ofstream(half_file) << j.dump(2);
      out.half = data::readManifest(half_file);

      train::SceneTrainingConfig c;
      c.encoder_config.conv_planes = {4, 6, 8, 12, 12, 12, 12, 16, 16};
      c.encoder_config.seed = 11;
      c.classes = 3;
      c.hierarchical_k2 = 3;
      c.fine_hyper_hidden = 16;
      c.fine_hidden = 32;
      c.features.passes = 4;
      c.features.scr_passes = 1;
      c.features.frames_per_batch = 8;
      c.features.max_voxels_per_frame = 64;
      c.pooling = ops::sparse::GlobalPoolMode::Max;
      c.scg.epochs = 40;
      c.scg.batch = 16;
      c.scg.max_lr = 1e-2;
      c.fine = c.scg;
      c.scr.epochs = 1;
      c.scr.rsd.enabled = false;
      c.scr.frames_per_step = 4;
      c.scr.voxels_per_frame = 16;
      c.output = dir / "h.llt";
      out.training_log = train::trainScene(context(), out.half, c).log;
      out.model = c.output;
      return out;
    }();
    return f;
  }

  // The localizer's results on every frame of the manifest's sequence `index` of `split`.
  std::vector<localize::LocalizationResult> classify(localize::Localizer& localizer, const data::Manifest& m,
                                                     bool train_split, std::vector<Eigen::Isometry3d>* truth) {
    const data::SequenceSpec& spec = train_split ? m.train.at(0) : m.test.at(0);
    const data::Sequence seq = data::openSequence(spec);
    std::vector<localize::LocalizationResult> out;
    for (size_t i = 0; i < seq.size(); ++i) {
      out.push_back(localizer.localize(seq.loadPoints(i).points));
      if (truth) truth->push_back(seq.frame(i).sensor_to_world);
    }
    return out;
  }
};

TEST_F(HierarchicalFusionTest, TrainingReportsTheLevelTwoStage) {
  const Fixture& f = fixture();
  const auto& fine = f.training_log.at("fine");
  std::printf("level-1 accuracy %.3f, level-2 accuracy %.3f, level-2 stage %.1f s\n",
              f.training_log.at("scg").back().at("accuracy").get<double>(), fine.at("accuracy").get<double>(),
              fine.at("seconds").get<double>());
  ASSERT_EQ(fine.at("epochs").size(), 40u);
  EXPECT_GT(fine.at("seconds").get<double>(), 0.0);
  // Nine fine clusters of 120 m: the level-2 head must beat chance (1/3) clearly.
  EXPECT_GT(fine.at("accuracy").get<double>(), 0.6);
  const auto model = model::LightLocModel::load(context(), f.model);
  ASSERT_TRUE(model->hierarchical());
  EXPECT_EQ(model->fine_centres.size(), 9u);
}

TEST_F(HierarchicalFusionTest, ConfidenceIsHighNearTrainingFramesAndLowFarFromThem) {
  const Fixture& f = fixture();
  localize::Localizer localizer(context(), f.model);
  // The full training drive: its first half trained the model, its second half is new ground.
  const auto results = classify(localizer, f.full, true, nullptr);
  double near = 0.0, far = 0.0;
  size_t n_near = 0, n_far = 0;
  for (size_t i = 0; i < results.size(); ++i) {
    ASSERT_TRUE(results[i].hierarchical);
    // Frames well inside the trained half vs well beyond it (>= 40 m from the last trained frame).
    if (i + 5 < kTrainedFrames) near += results[i].hierarchical_confidence, ++n_near;
    if (i >= kTrainedFrames + 10) far += results[i].hierarchical_confidence, ++n_far;
  }
  ASSERT_GT(n_near, 10u);
  ASSERT_GT(n_far, 10u);
  near /= n_near;
  far /= n_far;
  std::printf("mean confidence near %.3f, far %.3f\n", near, far);
  EXPECT_GT(near, 0.5);
  // Measured 0.61 near vs 0.49 far with this tiny random-encoder model.
  EXPECT_LT(far, 0.9 * near);
}

TEST_F(HierarchicalFusionTest, FusionRemovesMostOfTheOdometryDrift) {
  const Fixture& f = fixture();
  localize::Localizer localizer(context(), f.model);
  // The trained stretch of the training drive, with odometry drifting 20 mrad/m in heading and
  // 10 % in scale (tens of metres off after 120 m, LOAM-on-QEOxford-sized drift), fused by the
  // library call `lightloc fuse` runs.
  const localize::SelectedFrames selected = localize::selectFrames(data::openSequence(f.half.train.at(0)), {});
  ASSERT_EQ(selected.sequence.size(), kTrainedFrames);
  std::vector<Eigen::Isometry3d> gt;
  for (const data::FrameInfo& info : selected.sequence.frames()) gt.push_back(info.sensor_to_world);
  localize::SequenceFusionOptions options;
  options.drift = DriftOptions{0.02, 0.1};
  // Nine fine clusters over 120 m put frames up to ~7 m from their centre: V = 25 m^2 * (1 - c)
  // (docs/slam.md, tuning).
  options.fusion.kalman.measurement_variance_scale = 25.0;
  const localize::SequenceFusion r = localize::fuseSequence(localizer, selected, gt, options);
  ASSERT_TRUE(r.frames.at(0).localization && r.frames[0].localization->hierarchical);
  const double odo = r.odometry_mean_error_m, fus = r.fused_mean_error_m;
  std::printf("mean position error: odometry %.2f m, fused %.2f m\n", odo, fus);
  EXPECT_GT(odo, 5.0) << "the drift must be large enough to matter";
  EXPECT_LT(fus, 0.5 * odo);
}

}  // namespace
}  // namespace lightloc::slam
