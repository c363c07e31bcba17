// Training split over the ranks of an MPI job (run under mpirun -np 2 and 3) against one process:
// with --deterministic-reduce pre-training and SCR give bit-identical weights and losses for any
// number of ranks; with the plain allreduce they agree within the documented fp32 bound; a
// checkpoint written by N ranks resumes in one process and one written alone resumes in N.
#include "lightloc/parallel/communicator.h"
#include "lightloc/train/backbone_trainer.h"
#include "lightloc/train/scene_training.h"
#include "ops/nn/module.h"
#include "ops/nn/schedule.h"
#include "ops/tensor/tensor_file.h"
#include "tests/lightloc/sim/sim_test_scene.h"
#include "tests/lightloc/train/synthetic_backbone_scene.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <cmath>
#include <cstring>

namespace lightloc::train {
namespace {

parallel::Communicator& world() { return parallel::processCommunicator(); }

// A folder every rank sees: rank 0's temporary folder (one host).
std::filesystem::path sharedDir() {
  std::string path = world().isRoot() ? test::makeTempDir().string() : std::string();
  std::vector<char> text(512, '\0');
  std::copy(path.begin(), path.end(), text.begin());
  world().broadcast(std::span<char>(text), 0);
  return std::filesystem::path(text.data());
}

class TrainingMpiTest : public test::GpuTest {
 protected:
  // Three scenes, three frames per scene and step: 9 units, so that 2 ranks split scene 1.
  static std::vector<BackboneScene> scenes() {
    return {syntheticScene("alpha", 1, 10), syntheticScene("beta", 2, 8), syntheticScene("gamma", 3, 9)};
  }
  static BackboneConfig config(uint32_t epochs = 1, uint32_t steps = 3) { return tinyBackboneConfig(epochs, steps, 3); }
  static BackboneParallel job(parallel::Communicator* comm, bool deterministic) {
    BackboneParallel p;
    p.comm = comm;
    p.deterministic_reduce = deterministic;
    p.prefetch_frames = 4;
    return p;
  }
  static std::vector<std::vector<float>> weights(BackboneTrainer& t) {
    std::vector<std::vector<float>> out;
    for (ops::Parameter* p : ops::parameters(t.encoder())) out.push_back(p->value.download());
    for (size_t s = 0; s < t.scenes(); ++s)
      for (ops::Parameter* p : ops::parameters(t.head(s))) out.push_back(p->value.download());
    return out;
  }
  static std::vector<std::vector<double>> losses(BackboneTrainer& t) {
    std::vector<std::vector<double>> out;
    for (const BackboneEpochLog& e : t.history()) out.push_back(e.scene_losses);
    return out;
  }
  static void expectBitIdentical(const std::vector<std::vector<float>>& a, const std::vector<std::vector<float>>& b) {
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_EQ(a[i].size(), b[i].size());
      EXPECT_EQ(0, std::memcmp(a[i].data(), b[i].data(), a[i].size() * 4)) << "tensor " << i;
    }
  }
};

TEST_F(TrainingMpiTest, DeterministicPretrainingIsOneProcessBitForBit) {
  ASSERT_GT(world().size(), 1);
  BackboneTrainer shared(context(), scenes(), config(), job(&world(), true));
  std::vector<BackboneStepReport> steps;
  shared.train({}, [&](const BackboneStepReport& r) { steps.push_back(r); });
  ASSERT_EQ(steps.size(), 3u);
  EXPECT_LT(steps[0].local_frames, 9u) << "this rank trained only its share";
  EXPECT_GT(steps[0].reduce_seconds, 0.0);
  if (world().isRoot()) {
    auto local = parallel::makeLocalCommunicator();
    BackboneTrainer alone(context(), scenes(), config(), job(local.get(), true));
    const auto initial = weights(alone);
    alone.train({});
    expectBitIdentical(weights(shared), weights(alone));
    EXPECT_EQ(losses(shared), losses(alone));
    EXPECT_NE(weights(alone), initial) << "the steps moved the weights";
  }
  world().barrier();
}

// The plain allreduce sums the ranks' partial gradients in another order than one process does:
// each step's gradient differs by fp32 rounding, and AdamW may turn that into up to one learning
// rate per step on a weight whose gradient is near zero. The documented bound (docs/scale-out.md):
// |w_N - w_1| <= 2 x (sum of the steps' learning rates); losses and gradient norms of the first
// step within 1e-5 (relative), later ones within 1 %. The norms catch a wrongly scaled share,
// which AdamW's normalisation would hide from the weights.
TEST_F(TrainingMpiTest, PlainAllreduceMatchesOneProcessWithinTheFp32Bound) {
  BackboneTrainer shared(context(), scenes(), config(1, 4), job(&world(), false));
  std::vector<BackboneStepReport> shared_steps;
  shared.train({}, [&](const BackboneStepReport& r) { shared_steps.push_back(r); });
  if (world().isRoot()) {
    BackboneTrainer alone(context(), scenes(), config(1, 4));
    std::vector<BackboneStepReport> alone_steps;
    alone.train({}, [&](const BackboneStepReport& r) { alone_steps.push_back(r); });
    ASSERT_EQ(shared_steps.size(), alone_steps.size());
    double lr_sum = 0.0;
    for (size_t i = 0; i < alone_steps.size(); ++i) {
      lr_sum += alone_steps[i].lr;
      EXPECT_NEAR(shared_steps[i].grad_norm, alone_steps[i].grad_norm,
                  (i == 0 ? 1e-5 : 1e-2) * alone_steps[i].grad_norm)
          << "step " << i;
      for (size_t s = 0; s < 3; ++s) {
        const double a = alone_steps[i].scene_losses[s], b = shared_steps[i].scene_losses[s];
        EXPECT_NEAR(b, a, (i == 0 ? 1e-5 : 1e-2) * a) << "step " << i << " scene " << s;
      }
    }
    const auto wa = weights(alone), wb = weights(shared);
    double worst = 0.0;
    for (size_t t = 0; t < wa.size(); ++t)
      for (size_t i = 0; i < wa[t].size(); ++i) worst = std::max(worst, double(std::abs(wa[t][i] - wb[t][i])));
    std::printf("plain allreduce, %d ranks: largest weight difference %.3g (bound %.3g)\n", world().size(), worst,
                2.0 * lr_sum);
    EXPECT_LE(worst, 2.0 * lr_sum);
  }
  world().barrier();
}

TEST_F(TrainingMpiTest, CheckpointsResumeWithAnotherNumberOfRanks) {
  const std::filesystem::path dir = sharedDir();
  auto local = parallel::makeLocalCommunicator();
  std::vector<std::vector<float>> straight;
  if (world().isRoot()) {
    BackboneTrainer t(context(), scenes(), config(2, 2), job(local.get(), true));
    t.train({});
    straight = weights(t);
    // Half a run alone, for the job to finish.
    BackboneTrainer half(context(), scenes(), config(2, 2), job(local.get(), true));
    half.train(dir / "alone.ckpt", {}, {}, 1);
  }
  {  // Half a run by the job (rank 0 writes), finished alone below.
    BackboneTrainer half(context(), scenes(), config(2, 2), job(&world(), true));
    half.train(dir / "job.ckpt", {}, {}, 1);
  }
  world().barrier();  // both checkpoints are on disk
  BackboneTrainer finished_by_job(context(), scenes(), config(2, 2), job(&world(), true));
  finished_by_job.loadCheckpoint(dir / "alone.ckpt");
  finished_by_job.train({});
  if (world().isRoot()) {
    BackboneTrainer finished_alone(context(), scenes(), config(2, 2), job(local.get(), true));
    finished_alone.loadCheckpoint(dir / "job.ckpt");
    EXPECT_EQ(finished_alone.stepsDone(), 2u);
    finished_alone.train({});
    expectBitIdentical(weights(finished_alone), straight);
    expectBitIdentical(weights(finished_by_job), straight);
  }
  world().barrier();
}

// SCR of a whole scene training run (20 simulated frames, 5 per step in units of 2): the job's
// model file holds exactly the tensors of one process's.
TEST_F(TrainingMpiTest, DeterministicSceneTrainingWritesOneProcesssModel) {
  const std::filesystem::path dir = sharedDir();
  // Every rank simulates the same small dataset (deterministic) into its own folder.
  const data::Manifest manifest = test::writeTrainingTestDataset(test::makeTempDir());

  SceneTrainingConfig c;
  c.encoder_config.conv_planes = {4, 6, 8, 12, 12, 12, 12, 16, 16};
  c.encoder_config.seed = 11;
  c.classes = 5;
  c.features.passes = 1;
  c.features.scr_passes = 1;
  c.features.frames_per_batch = 4;
  c.features.max_voxels_per_frame = 128;
  c.scg.epochs = 3;
  c.scg.batch = 8;
  c.scr.epochs = 12;  // the smallest RSD schedule with 2-epoch windows: RSD's medians are exchanged too
  c.scr.frames_per_step = 5;
  c.scr.voxels_per_frame = 32;
  c.map_voxel_m = 0.0;
  c.parallel.deterministic_reduce = true;
  c.parallel.unit_frames = 2;
  c.resume = false;

  SceneTrainingConfig shared = c;
  shared.parallel.comm = &world();
  shared.output = dir / "job.llt";
  ASSERT_TRUE(trainScene(context(), manifest, shared).finished);
  world().barrier();
  if (world().isRoot()) {
    auto local = parallel::makeLocalCommunicator();
    SceneTrainingConfig alone = c;
    alone.parallel.comm = local.get();
    alone.output = dir / "alone.llt";
    ASSERT_TRUE(trainScene(context(), manifest, alone).finished);
    const ops::TensorFile a = ops::readTensorFile(dir / "alone.llt");
    const ops::TensorFile b = ops::readTensorFile(dir / "job.llt");
    ASSERT_EQ(a.tensors.size(), b.tensors.size());
    for (size_t i = 0; i < a.tensors.size(); ++i) {
      EXPECT_EQ(a.tensors[i].name, b.tensors[i].name);
      EXPECT_EQ(a.tensors[i].data, b.tensors[i].data) << a.tensors[i].name << " differs";
    }
  }
  EXPECT_EQ(std::filesystem::exists(dir / "job.llt.ckpt"), false) << "finished: the checkpoint is removed";
  world().barrier();
}

}  // namespace
}  // namespace lightloc::train
