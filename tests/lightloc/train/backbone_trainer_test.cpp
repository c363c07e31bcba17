// Backbone pre-training on two tiny synthetic scenes (points on a ground plane and a few boxes,
// seen from known poses): the loss falls, the encoder's gradient is the sum of the per-head
// gradients, a resumed run is bit-identical to an uninterrupted one, and bad checkpoints are refused.
#include "lightloc/train/backbone_trainer.h"

#include "base/error.h"
#include "lightloc/model/lightloc_model.h"
#include "tests/lightloc/train/synthetic_backbone_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace lightloc::train {
namespace {

class BackboneTrainerTest : public test::GpuTest {
 protected:
  static std::vector<BackboneScene> scenes() { return {syntheticScene("alpha", 1, 10), syntheticScene("beta", 2, 8)}; }

  static BackboneConfig tinyConfig(uint32_t epochs, uint32_t steps_per_epoch) {
    return tinyBackboneConfig(epochs, steps_per_epoch, 2);
  }

  // Every parameter of the encoder and the heads, downloaded.
  static std::vector<std::vector<float>> allWeights(BackboneTrainer& trainer) {
    std::vector<std::vector<float>> out;
    for (ops::Parameter* p : ops::parameters(trainer.encoder())) out.push_back(p->value.download());
    for (size_t s = 0; s < trainer.scenes(); ++s)
      for (ops::Parameter* p : ops::parameters(trainer.head(s))) out.push_back(p->value.download());
    return out;
  }

  static std::vector<std::vector<float>> encoderGradients(BackboneTrainer& trainer) {
    std::vector<std::vector<float>> out;
    for (ops::Parameter* p : ops::parameters(trainer.encoder())) out.push_back(p->grad.download());
    return out;
  }
};

TEST_F(BackboneTrainerTest, LossFallsOnBothScenes) {
  BackboneTrainer trainer(context(), scenes(), tinyConfig(14, 6));
  std::vector<std::vector<double>> losses;
  trainer.train("", [&](const BackboneStepReport& r) {
    losses.push_back(r.scene_losses);
    EXPECT_GT(r.frames_per_second, 0.0);
  });
  ASSERT_EQ(losses.size(), 84u);
  ASSERT_EQ(trainer.history().size(), 14u);
  for (size_t s = 0; s < 2; ++s) {
    // Initially the heads output ~0, i.e. the loss is the mean |centred world coordinate| (~18 m).
    // Measured over 84 steps: the last six average 11.6-12.3 m (32 and 39 % lower; the issue asks
    // for 30 %); without a working gradient through heads and encoder the loss only jitters around
    // its start (+-1.5 m). The margin depends on the voxel draws: the earlier per-scene stream gave
    // 34 and 36 %, another per-slot stream 23 and 37 %.
    double first = 0.0, last = 0.0;
    for (size_t i = 0; i < 6; ++i) first += losses[i][s] / 6.0;
    for (size_t i = losses.size() - 6; i < losses.size(); ++i) last += losses[i][s] / 6.0;
    EXPECT_GT(first, 10.0) << "scene " << s;
    std::printf("scene %zu: first six steps %.2f m, last six %.2f m (%.0f %% lower)\n", s, first, last,
                100.0 * (1.0 - last / first));
    EXPECT_LT(last, 0.70 * first) << "scene " << s << ": first six " << first << ", last six " << last;
  }
}

TEST_F(BackboneTrainerTest, EncoderGradientIsTheSumOverHeads) {
  BackboneTrainer trainer(context(), scenes(), tinyConfig(1, 3));
  trainer.accumulateScene(0, 1, false);
  const auto g0 = encoderGradients(trainer);
  trainer.accumulateScene(1, 1, false);
  const auto g1 = encoderGradients(trainer);
  trainer.accumulateScene(0, 1, false);
  trainer.accumulateScene(1, 1, true);
  const auto both = encoderGradients(trainer);
  ASSERT_EQ(both.size(), g0.size());
  bool any_nonzero = false;
  for (size_t t = 0; t < both.size(); ++t) {
    std::vector<float> sum(g0[t].size());
    for (size_t i = 0; i < sum.size(); ++i) {
      sum[i] = g0[t][i] + g1[t][i];
      any_nonzero = any_nonzero || (g0[t][i] != 0.0f && g1[t][i] != 0.0f);
    }
    EXPECT_EQ(both[t], sum) << "encoder tensor " << t;
  }
  EXPECT_TRUE(any_nonzero) << "both heads must send gradient into the encoder";
}

TEST_F(BackboneTrainerTest, ResumedRunIsBitIdentical) {
  const auto dir = test::makeTempDir();
  const BackboneConfig config = tinyConfig(2, 3);
  BackboneTrainer straight(context(), scenes(), config);
  straight.train(dir / "straight.ckpt");

  {  // "killed" after the first epoch: only its checkpoint survives
    BackboneTrainer first(context(), scenes(), config);
    first.train(dir / "resumed.ckpt", {}, {}, 1);
    ASSERT_EQ(first.epochsDone(), 1u);
  }
  BackboneTrainer resumed(context(), scenes(), config);
  resumed.loadCheckpoint(dir / "resumed.ckpt");
  EXPECT_EQ(resumed.stepsDone(), 3u);
  ASSERT_EQ(resumed.history().size(), 1u);
  resumed.train(dir / "resumed.ckpt");
  EXPECT_EQ(resumed.stepsDone(), 6u);
  EXPECT_EQ(allWeights(resumed), allWeights(straight));
  ASSERT_EQ(resumed.history().size(), 2u);
  EXPECT_EQ(resumed.history()[1].scene_losses, straight.history()[1].scene_losses);

  // The encoder file loads into a frozen encoder with the trained weights.
  resumed.saveEncoderFile(dir / "encoder.llt", 1.0);
  const model::EncoderFileInfo info = model::readEncoderInfo(dir / "encoder.llt");
  EXPECT_EQ(info.config.conv_planes, config.encoder.conv_planes);
  model::Encoder frozen(context(), info.config);
  model::loadEncoderWeights(dir / "encoder.llt", frozen);
  EXPECT_EQ(frozen.kernelOf(9).value.download(), resumed.encoder().kernelOf(9).value.download());
}

// Memory bounded by the read-ahead, not by the list: 2,000 frames through a queue of 3.
TEST_F(BackboneTrainerTest, AFrameListFarLargerThanTheReadAheadTrainsWithinIt) {
  std::vector<BackboneScene> one;
  one.push_back(syntheticScene("long", 3, 2000));
  BackboneParallel parallel;
  parallel.prefetch_frames = 3;
  BackboneTrainer trainer(context(), std::move(one), tinyConfig(1, 4), parallel);
  trainer.train({});
  EXPECT_EQ(trainer.stepsDone(), 4u);
  EXPECT_EQ(trainer.peakPrefetchedFrames(), 3u) << "the read-ahead fills while the device trains, and stops there";
  parallel.prefetch_frames = 0;
  EXPECT_THROW(BackboneTrainer(context(), scenes(), tinyConfig(1, 1), parallel), InputError);
}

TEST_F(BackboneTrainerTest, RefusesCorruptTruncatedAndForeignCheckpoints) {
  const auto dir = test::makeTempDir();
  BackboneTrainer trainer(context(), scenes(), tinyConfig(1, 2));
  trainer.saveCheckpoint(dir / "good.ckpt");
  std::ifstream in(dir / "good.ckpt", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);

  std::string flipped = bytes;
  flipped[flipped.size() / 2] ^= 0x40;
  std::ofstream(dir / "flipped.ckpt", std::ios::binary) << flipped;
  std::ofstream(dir / "truncated.ckpt", std::ios::binary) << bytes.substr(0, bytes.size() / 3);
  EXPECT_THROW(trainer.loadCheckpoint(dir / "flipped.ckpt"), InputError);
  EXPECT_THROW(trainer.loadCheckpoint(dir / "truncated.ckpt"), InputError);
  EXPECT_THROW(trainer.loadCheckpoint(dir / "missing.ckpt"), InputError);

  BackboneConfig other = tinyConfig(1, 2);
  other.max_lr = 1e-3;
  BackboneTrainer different(context(), scenes(), other);
  EXPECT_THROW(different.loadCheckpoint(dir / "good.ckpt"), InputError);
  // Another initialisation is another run (the He start of scripts/pretrain-encoder.sh).
  BackboneConfig he = tinyConfig(1, 2);
  he.encoder.init = model::EncoderInit::kHeNormal;
  BackboneTrainer he_trainer(context(), scenes(), he);
  EXPECT_THROW(he_trainer.loadCheckpoint(dir / "good.ckpt"), InputError);
  EXPECT_EQ(he.toJson().value("encoder_init", ""), "he");
  EXPECT_FALSE(tinyConfig(1, 2).toJson().contains("encoder_init"));
  // An encoder file is not a checkpoint.
  trainer.saveEncoderFile(dir / "encoder.llt", 0.0);
  EXPECT_THROW(trainer.loadCheckpoint(dir / "encoder.llt"), InputError);
  trainer.loadCheckpoint(dir / "good.ckpt");  // the intact file still loads
}

// Issue 18: a checkpoint resumed on other frames of the same scene names (the settings the same)
// mixed two datasets; now it is refused, saying which scene and what changed.
TEST_F(BackboneTrainerTest, RefusesACheckpointOfOtherData) {
  const auto dir = test::makeTempDir();
  BackboneTrainer trainer(context(), scenes(), tinyConfig(1, 2));
  trainer.saveCheckpoint(dir / "good.ckpt");
  BackboneTrainer more_frames(context(), {syntheticScene("alpha", 1, 12), syntheticScene("beta", 2, 8)},
                              tinyConfig(1, 2));
  try {
    more_frames.loadCheckpoint(dir / "good.ckpt");
    FAIL() << "a checkpoint of other data was resumed";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("good.ckpt"), std::string::npos) << m;
    EXPECT_NE(m.find("scene 'alpha'"), std::string::npos) << m;
    EXPECT_NE(m.find("had 10 frames, now 12"), std::string::npos) << m;
  }
  BackboneTrainer same(context(), scenes(), tinyConfig(1, 2));
  same.loadCheckpoint(dir / "good.ckpt");  // the same data still resumes
}

// `scene` with the frames in `broken` unreadable (their loads throw InputError, as a corrupt scan does).
BackboneScene withUnreadableFrames(BackboneScene scene, std::vector<size_t> broken,
                                   std::shared_ptr<std::vector<size_t>> loads) {
  const data::Sequence good = scene.sequences[0];
  auto loader = [good, broken, loads](const data::FrameInfo& frame) {
    const size_t i = static_cast<size_t>(frame.timestamp);  // syntheticScene: timestamp = index
    loads->push_back(i);
    if (std::find(broken.begin(), broken.end(), i) != broken.end()) {
      throw InputError(frame.file.string() + ": size 7 bytes is not a multiple of the 16-byte record");
    }
    return good.loadPoints(i);
  };
  scene.sequences[0] = data::Sequence(good.name(), good.frames(), loader);
  return scene;
}

// Issue 18 item 2 follow-up: an unreadable frame stopped pre-training when a step drew it. It is
// now found before training, skipped (listed in the scene, left out of every step) and the mean
// taken over the rest; two of ten (more than 10 %) refuse the scene, naming the files.
TEST_F(BackboneTrainerTest, UnreadableFramesAreSkippedBeforeTraining) {
  auto loads = std::make_shared<std::vector<size_t>>();
  std::vector<BackboneScene> one = {withUnreadableFrames(syntheticScene("alpha", 1, 10), {4}, loads)};
  BackboneTrainer trainer(context(), one, tinyConfig(1, 0));
  ASSERT_EQ(trainer.scene(0).skipped.size(), 1u);
  EXPECT_EQ(trainer.scene(0).skipped[0].file, "alpha/4.bin");
  EXPECT_NE(trainer.scene(0).skipped[0].reason.find("not a multiple"), std::string::npos);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < 10; ++i) {
    if (i != 4) sum += one[0].sequences[0].frame(i).sensor_to_world.translation();
  }
  EXPECT_LT((trainer.scene(0).mean - sum / 9.0).norm(), 1e-9);
  EXPECT_EQ(trainer.stepsPerEpoch(), 5u);  // 9 frames, 2 per step
  loads->clear();
  trainer.train({});
  EXPECT_EQ(trainer.epochsDone(), 1u);
  EXPECT_EQ(std::count(loads->begin(), loads->end(), size_t{4}), 0) << "the skipped frame was loaded in training";

  std::vector<BackboneScene> two = {withUnreadableFrames(syntheticScene("alpha", 1, 10), {2, 7}, loads)};
  try {
    BackboneTrainer refused(context(), two, tinyConfig(1, 0));
    FAIL() << "2 of 10 unreadable frames were accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("2 of 10 training frames cannot be used"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("alpha/2.bin"), std::string::npos) << e.what();
  }
}

TEST_F(BackboneTrainerTest, RejectsBadSetups) {
  EXPECT_THROW(BackboneTrainer(context(), {}, tinyConfig(1, 1)), InputError);
  BackboneConfig zero = tinyConfig(1, 1);
  zero.frames_per_step = 0;
  EXPECT_THROW(BackboneTrainer(context(), scenes(), zero), InputError);
}

}  // namespace
}  // namespace lightloc::train
