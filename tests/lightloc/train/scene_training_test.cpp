// End-to-end training on a tiny simulated street (tiny widths, few frames): the losses fall below
// stated bounds, the model file holds the training mean and centres, an interrupted run resumes
// from its checkpoint to bit-identical weights, and a corrupt checkpoint is refused.
#include "lightloc/train/scene_training.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"
#include "lightloc/sim/dataset_writer.h"
#include "lightloc/sim/simulation.h"
#include "ops/tensor/tensor_file.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <cmath>
#include <filesystem>
#include <fstream>

namespace lightloc::train {
namespace {

using test::GpuTest;

class SceneTrainingTest : public GpuTest {
 protected:
  // One simulated dataset shared by the tests of this process (sim_test_scene.h).
  static const data::Manifest& manifest() {
    static const data::Manifest m = test::writeTrainingTestDataset(test::makeTempDir());
    return m;
  }

  static SceneTrainingConfig tinyConfig(const std::filesystem::path& out) {
    SceneTrainingConfig c;
    c.encoder_config.conv_planes = {4, 6, 8, 12, 12, 12, 12, 16, 16};
    c.encoder_config.seed = 11;
    c.classes = 5;
    c.features.passes = 2;
    c.features.scr_passes = 1;
    c.features.frames_per_batch = 4;
    c.features.max_voxels_per_frame = 256;
    c.scg.epochs = 15;
    c.scg.batch = 8;
    c.scr.epochs = 12;  // the smallest RSD schedule with 2-epoch windows
    c.scr.frames_per_step = 2;
    c.scr.voxels_per_frame = 64;
    c.output = out;
    return c;
  }
};

TEST_F(SceneTrainingTest, LossesFallAndTheModelHoldsMeanAndCentres) {
  const auto dir = test::makeTempDir();
  std::vector<std::string> messages;
  TrainingEvents events;
  events.message = [&](const std::string& m) { messages.push_back(m); };
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  const SceneTrainingSummary s = trainScene(context(), manifest(), config, events);

  ASSERT_TRUE(s.finished);
  const auto& scg = s.log.at("scg");
  const auto& scr = s.log.at("scr");
  ASSERT_EQ(scg.size(), 15u);
  ASSERT_EQ(scr.size(), 12u);
  // Five position clusters of a 240 m street: the classifier must beat chance clearly.
  EXPECT_LT(scg.back().at("loss").get<double>(), 0.8 * scg.front().at("loss").get<double>());
  EXPECT_GT(scg.back().at("accuracy").get<double>(), 0.6);
  // Frames span 240 m, scans 40 m: with a random (not pre-trained) tiny encoder and 120 steps the
  // regressor learns mostly the classifier's coarse position; the loss must still fall clearly
  // (measured: about 78 -> 60 m; a broken input, target or update leaves it flat at ~78 m).
  const double first = scr.front().at("loss").get<double>(), last = scr.back().at("loss").get<double>();
  EXPECT_LT(last, 0.85 * first) << "SCR L1 " << first << " -> " << last;
  EXPECT_LT(last, 68.0);
  // RSD pruned and came back.
  EXPECT_LT(scr[6].at("frames").get<uint64_t>(), scr[0].at("frames").get<uint64_t>());
  EXPECT_EQ(scr[11].at("frames").get<uint64_t>(), scr[0].at("frames").get<uint64_t>());
  bool logged_rsd = false;
  for (const auto& m : messages) logged_rsd |= m.find("RSD: epoch") != std::string::npos;
  EXPECT_TRUE(logged_rsd);
  EXPECT_FALSE(std::filesystem::exists(dir / "m.llt.ckpt")) << "a finished run leaves no checkpoint";
  EXPECT_TRUE(std::filesystem::exists(dir / "m.llt.log.json"));

  const auto model = model::LightLocModel::load(context(), dir / "m.llt");
  const TrainingSet set = TrainingSet::fromManifest(manifest());
  EXPECT_LT((model->mean - set.mean).norm(), 1e-6);
  EXPECT_GT(model->mean.norm(), 1e5) << "the test route lies at UTM-sized coordinates";
  ASSERT_EQ(model->centres.size(), 5u);
  for (const auto& c : model->centres) EXPECT_LT(c.norm(), 150.0) << "centres are mean-centred";
}

// encoderOutputRms measures what scaleOutput then fixes: scaling by 1 / (RMS sqrt(C)) gives
// descriptors of RMS L2 norm 1 on the same frames (the --calibration-frames step of trainScene).
TEST_F(SceneTrainingTest, CalibrationScalesFreshDescriptorsToUnitNorm) {
  const TrainingSet set = TrainingSet::fromManifest(manifest());
  model::EncoderConfig ec = tinyConfig("unused").encoder_config;
  ec.init = model::EncoderInit::kHeNormal;
  model::Encoder encoder(context(), ec);
  model::VoxelConfig voxels;
  voxels.voxel_size = static_cast<float>(manifest().voxel_size);
  const double rms = encoderOutputRms(context(), encoder, set, voxels, 4);
  ASSERT_GT(rms, 0.0);
  const double channels = double(encoder.outChannels());
  encoder.scaleOutput(static_cast<float>(1.0 / (rms * std::sqrt(channels))));
  EXPECT_NEAR(encoderOutputRms(context(), encoder, set, voxels, 4) * std::sqrt(channels), 1.0, 1e-4);
}

TEST_F(SceneTrainingTest, ResumeAfterAnInterruptionGivesBitIdenticalWeights) {
  const auto dir = test::makeTempDir();
  SceneTrainingConfig config = tinyConfig(dir / "resumed.llt");
  config.scg.epochs = 4;
  TrainingEvents stop_early;
  int scr_epochs = 0;
  stop_early.epoch_done = [&](const std::string& phase, const nlohmann::json&) {
    return !(phase == "scr" && ++scr_epochs == 5);
  };
  EXPECT_FALSE(trainScene(context(), manifest(), config, stop_early).finished);
  ASSERT_TRUE(std::filesystem::exists(dir / "resumed.llt.ckpt"));
  EXPECT_FALSE(std::filesystem::exists(dir / "resumed.llt"));
  const SceneTrainingSummary resumed = trainScene(context(), manifest(), config);
  ASSERT_TRUE(resumed.finished);
  EXPECT_EQ(resumed.log.at("scr").size(), 12u);

  SceneTrainingConfig straight = config;
  straight.output = dir / "straight.llt";
  ASSERT_TRUE(trainScene(context(), manifest(), straight).finished);
  const ops::TensorFile a = ops::readTensorFile(dir / "resumed.llt");
  const ops::TensorFile b = ops::readTensorFile(dir / "straight.llt");
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (size_t i = 0; i < a.tensors.size(); ++i) {
    EXPECT_EQ(a.tensors[i].name, b.tensors[i].name);
    EXPECT_EQ(a.tensors[i].data, b.tensors[i].data) << a.tensors[i].name << " differs after resume";
  }
}

TEST_F(SceneTrainingTest, CorruptOrForeignCheckpointsAreRefused) {
  const auto dir = test::makeTempDir();
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  config.scg.epochs = 2;
  TrainingEvents stop;
  stop.epoch_done = [](const std::string&, const nlohmann::json&) { return false; };
  EXPECT_FALSE(trainScene(context(), manifest(), config, stop).finished);
  const auto ckpt = dir / "m.llt.ckpt";
  ASSERT_TRUE(std::filesystem::exists(ckpt));
  // Other settings: refused by name, not silently mixed.
  SceneTrainingConfig other = config;
  other.scr.max_lr = 1e-3;
  try {
    trainScene(context(), manifest(), other);
    FAIL() << "a checkpoint of other settings was resumed";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("m.llt.ckpt"), std::string::npos) << e.what();
  }
  std::filesystem::resize_file(ckpt, std::filesystem::file_size(ckpt) - 100);
  EXPECT_THROW(trainScene(context(), manifest(), config), InputError);
  config.resume = false;  // --restart ignores it
  config.scr.epochs = 11;
  config.scr.rsd.enabled = false;
  EXPECT_TRUE(trainScene(context(), manifest(), config).finished);
}

TEST_F(SceneTrainingTest, RefusesMoreClassesThanFrames) {
  const auto dir = test::makeTempDir();
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  config.classes = 1000;
  EXPECT_THROW(trainScene(context(), manifest(), config), InputError);
}

// Records whether the encoder passes started (the heavy work every early check must precede).
struct EncodeWatch {
  bool encoded = false;
  TrainingEvents events() {
    TrainingEvents e;
    e.progress = [this](const std::string& phase, uint64_t, uint64_t, double) { encoded |= phase == "encode"; };
    return e;
  }
};

// Issue 18: a checkpoint made on frames 0-11 resumed on frames 1-12 (exit 0, two datasets mixed).
// Now it is refused before any encoder pass, saying what changed; the same data still resumes.
TEST_F(SceneTrainingTest, ACheckpointOfOtherFramesIsRefusedBeforeTheEncoderPasses) {
  const auto dir = test::makeTempDir();
  data::Manifest first = manifest();
  ASSERT_FALSE(first.train.empty());
  first.train.resize(1);
  first.train[0].first_frame = 0;
  first.train[0].last_frame = 11;
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  config.features.passes = 1;  // short: two runs encode the frames
  config.scg.epochs = 1;
  config.scr.epochs = 1;
  config.scr.rsd.enabled = false;
  TrainingEvents stop;
  stop.epoch_done = [](const std::string&, const nlohmann::json&) { return false; };
  EXPECT_FALSE(trainScene(context(), first, config, stop).finished);

  data::Manifest shifted = first;
  shifted.train[0].first_frame = 1;
  shifted.train[0].last_frame = 12;
  EncodeWatch watch;
  try {
    trainScene(context(), shifted, config, watch.events());
    FAIL() << "a checkpoint of other frames was resumed";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("m.llt.ckpt"), std::string::npos) << m;
    EXPECT_NE(m.find("other training data"), std::string::npos) << m;
    EXPECT_NE(m.find("first scan"), std::string::npos) << m;
  }
  EXPECT_FALSE(watch.encoded) << "refused only after the encoder passes";
  EXPECT_TRUE(trainScene(context(), first, config).finished);
}

// Issue 18: a corrupt or foreign checkpoint, an invalid RSD configuration and an --out that is a
// folder were found only after the encoder passes; all are now refused before them.
TEST_F(SceneTrainingTest, LateChecksComeBeforeTheEncoderPasses) {
  const auto dir = test::makeTempDir();
  auto refusedEarly = [&](SceneTrainingConfig config, const std::string& expected) {
    EncodeWatch watch;
    try {
      trainScene(context(), manifest(), config, watch.events());
      ADD_FAILURE() << "not refused: " << expected;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
    EXPECT_FALSE(watch.encoded) << expected << ": refused only after the encoder passes";
  };
  SceneTrainingConfig config = tinyConfig(dir / "c.llt");
  std::ofstream(dir / "c.llt.ckpt", std::ios::binary) << "not a checkpoint at all";
  refusedEarly(config, "c.llt.ckpt");
  ops::TensorFile foreign;
  foreign.metadata = {{"kind", "lightloc-model"}};
  ops::writeTensorFile(dir / "f.llt.ckpt", foreign);
  refusedEarly(tinyConfig(dir / "f.llt"), "not a LightLoc training checkpoint");
  ops::TensorFile unknown;
  unknown.metadata = {{"kind", "lightloc-training-checkpoint"}, {"version", 2}, {"from_the_future", true}};
  ops::writeTensorFile(dir / "u.llt.ckpt", unknown);
  refusedEarly(tinyConfig(dir / "u.llt"), "checkpoint metadata: unknown field \"from_the_future\"");

  SceneTrainingConfig rsd = tinyConfig(dir / "r.llt");
  rsd.scr.epochs = 6;  // the default record window does not fit
  refusedEarly(rsd, "RSD config");

  std::filesystem::create_directories(dir / "d.llt");
  refusedEarly(tinyConfig(dir / "d.llt"), "is a folder");
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
}

// Issue 18: a frame the voxel grid cannot hold failed training naming neither file nor frame (the
// row was counted across the batch); now every frame is screened first, and when (nearly) all are
// unusable the run is refused naming frames, their files and the reason.
TEST_F(SceneTrainingTest, UnpackableFramesAreNamedByFrameAndFile) {
  const auto dir = test::makeTempDir();
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  config.voxel_size = 0.001f;  // 40 m of range is 40,000 voxels: beyond the packable +-32767
  try {
    trainScene(context(), manifest(), config);
    FAIL() << "trained on unpackable frames";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("training frames cannot be used"), std::string::npos) << m;
    EXPECT_NE(m.find(" frame 0 ("), std::string::npos) << m;
    EXPECT_NE(m.find(".bin)"), std::string::npos) << m;
    EXPECT_NE(m.find("packable range"), std::string::npos) << m;
  }
}

// Issue 18 item 2 follow-up: one unreadable scan stopped the whole training run. It is now skipped
// with a warning naming its file and the reason, counted in the log, and a run interrupted and
// resumed on the same data still finishes (the skipped set is decided before K-means, every time).
TEST_F(SceneTrainingTest, AnUnreadableScanIsSkippedNamedAndCounted) {
  const auto dir = test::makeTempDir();
  std::filesystem::copy(manifest().file.parent_path(), dir / "data", std::filesystem::copy_options::recursive);
  const data::Manifest copy = data::readManifest(dir / "data" / manifest().file.filename());
  const TrainingSet full = TrainingSet::fromManifest(copy);
  const std::filesystem::path broken = full.sequences[0].frame(5).file;
  ASSERT_EQ(broken.string().rfind((dir / "data").string(), 0), 0u) << broken << ": not in the copy";
  std::filesystem::resize_file(broken, 7);  // not a whole 16-byte KITTI record

  std::vector<std::string> warnings;
  const auto previous = data::setWarningHandler([&](const std::string& m) { warnings.push_back(m); });
  SceneTrainingConfig config = tinyConfig(dir / "m.llt");
  config.features.passes = 1;
  config.scg.epochs = 2;
  config.scr.epochs = 1;
  config.scr.rsd.enabled = false;
  TrainingEvents stop;
  stop.epoch_done = [](const std::string&, const nlohmann::json&) { return false; };
  EXPECT_FALSE(trainScene(context(), copy, config, stop).finished);
  const SceneTrainingSummary s = trainScene(context(), copy, config);
  data::setWarningHandler(previous);
  ASSERT_TRUE(s.finished);
  ASSERT_EQ(s.log["skipped_frames"].size(), 1u) << s.log["skipped_frames"].dump();
  EXPECT_EQ(s.log["skipped_frames"][0]["file"], broken.string());
  EXPECT_NE(s.log["skipped_frames"][0]["reason"].get<std::string>().find("not a multiple"), std::string::npos);
  EXPECT_EQ(s.log["frames"].get<size_t>(), full.frames.size() - 1);
  bool named = false;
  for (const std::string& w : warnings) named |= w.find(broken.string()) != std::string::npos;
  EXPECT_TRUE(named) << "no warning names " << broken;
}

}  // namespace
}  // namespace lightloc::train
