// Throughput of the training pipeline's stages at the released widths.
#include "tools/bench/training_bench.h"

#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/train/kmeans.h"
#include "lightloc/train/scg_trainer.h"
#include "lightloc/train/scr_trainer.h"
#include "lightloc/train/training_features.h"
#include "runtime/context.h"
#include "tools/bench/bench_util.h"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace lightloc::bench {

int runTrainingBench(const TrainingBenchOptions& options) {
  using Clock = std::chrono::steady_clock;
  const data::Manifest manifest = data::readManifest(options.manifest);
  train::TrainingSet set = train::TrainingSet::fromManifest(manifest);
  if (set.frames.size() > options.frames) set.frames.resize(options.frames);
  auto context = rt::Context::create();
  model::EncoderConfig encoder_config;
  if (options.half_width) encoder_config.conv_planes = {16, 32, 64, 128, 128, 128, 128, 256, 256};
  const uint32_t classes = 25;
  model::ModelConfig mc = model::ModelConfig::released(encoder_config, classes);
  mc.voxels.voxel_size = static_cast<float>(manifest.voxel_size);
  model::LightLocModel model(*context, mc);
  std::printf("training pipeline on %s, %zu frames of %s, encoder %s (%llu parameters), k = %u, C = %llu, H = %llu\n",
              deviceSummary(*context).c_str(), set.frames.size(), manifest.name.c_str(),
              options.half_width ? "half width" : "full width",
              static_cast<unsigned long long>(model.encoder().parameterCount()), classes,
              static_cast<unsigned long long>(mc.regressor.channels),
              static_cast<unsigned long long>(mc.regressor.hidden));

  train::FeatureConfig fc;
  fc.passes = 1;
  fc.scr_passes = 1;
  const train::TrainingFeatures features = train::encodeTrainingFeatures(*context, model.encoder(), set, mc.voxels, fc);
  std::printf(
      "SCG buffer fill (voxelize + encoder + pooling + cache): %.2f frames/s (%.0f ms/frame), %llu cached voxels\n",
      features.encoded_frames / features.seconds, 1000.0 * features.seconds / features.encoded_frames,
      static_cast<unsigned long long>(features.descriptors->rows()));

  std::vector<int32_t> labels(set.frames.size());
  for (size_t i = 0; i < labels.size(); ++i) labels[i] = static_cast<int32_t>(i % classes);
  train::ScgConfig scg;
  scg.epochs = 4;
  scg.batch = static_cast<uint32_t>(std::min<size_t>(512, set.frames.size()));
  train::ScgTrainer scg_trainer(*context, model.classifier(), *features.pooled, labels, scg);
  scg_trainer.runEpoch(0);  // warm-up: pipelines
  auto t0 = Clock::now();
  uint64_t steps = 0;
  for (uint32_t e = 1; e < scg.epochs; ++e) steps += scg_trainer.runEpoch(e).steps;
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::printf("SCG step (batch %u): %.1f steps/s = %.0f buffer frames/s\n", scg_trainer.batch(), steps / s,
              steps * scg_trainer.batch() / s);

  train::ScrConfig scr;
  scr.epochs = 1 + options.scr_steps;
  scr.frames_per_step = std::min<uint32_t>(options.frames_per_step, static_cast<uint32_t>(set.frames.size()));
  scr.rsd.enabled = false;
  train::ScrTrainer scr_trainer(*context, model, features, labels, scr);
  scr_trainer.computeClassFeatures();
  scr_trainer.runEpoch(0);  // warm-up
  t0 = Clock::now();
  uint64_t rows = 0, scr_steps = 0;
  double loss = 0.0;
  for (uint32_t e = 1; e < scr.epochs; ++e) {
    const train::ScrEpoch r = scr_trainer.runEpoch(e);
    rows += r.rows;
    scr_steps += r.steps;
    loss = r.loss;
  }
  s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double flops = model.regressor().trainingFlops(rows);
  std::printf(
      "SCR step (%u frames x %u voxels): %.0f samples/s = %.1f frames/s at 256 voxels/frame, %.1f GFLOP/s, "
      "%.2f s/step\n",
      scr.frames_per_step, scr.voxels_per_frame, rows / s, rows / s / 256.0, flops / s * 1e-9, s / scr_steps);
  std::printf("released SCR epoch (156,948 frames, 614 steps of 65,536 samples) at this rate: %.1f h\n",
              156948.0 * 256.0 / (rows / s) / 3600.0);
  return std::isfinite(loss) ? 0 : 1;
}

}  // namespace lightloc::bench
