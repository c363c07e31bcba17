// Backbone pre-training throughput: BackboneTrainer steps on the given scenes, frames/s per step.
#include "tools/bench/pretrain_bench.h"

#include "lightloc/train/backbone_trainer.h"
#include "runtime/context.h"
#include "tools/bench/bench_util.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lightloc::bench {

int runPretrainBench(const PretrainBenchOptions& options) {
  auto context = rt::Context::create();
  train::BackboneConfig config;
  if (!options.full_width) config.encoder.conv_planes = {16, 32, 64, 128, 128, 128, 128, 256, 256};
  config.frames_per_step = options.frames_per_step;
  config.voxels_per_frame = options.voxels_per_frame;
  config.epochs = 1;
  config.steps_per_epoch = options.steps + 1;
  std::vector<train::BackboneScene> scenes;
  for (const std::string& m : options.manifests) scenes.push_back(train::sceneFromManifest(m));
  train::BackboneTrainer trainer(*context, std::move(scenes), config);
  std::printf(
      "backbone pre-training on %s: encoder %s (%llu parameters), %zu scene(s) x %u frames per step, "
      "%u voxels per frame; one warm-up step, then %u timed\n",
      deviceSummary(*context).c_str(), options.full_width ? "full width" : "half width",
      static_cast<unsigned long long>(trainer.encoder().parameterCount()), trainer.scenes(), options.frames_per_step,
      options.voxels_per_frame, options.steps);
  std::vector<double> rates;
  bool finite = true;
  for (uint32_t i = 0; i <= options.steps; ++i) {
    const train::BackboneStepReport r = trainer.step();
    for (double l : r.scene_losses) finite = finite && std::isfinite(l);
    const uint64_t frames = uint64_t(options.frames_per_step) * trainer.scenes();
    std::printf("step %u%s: %.2f s, %.2f frames/s (%.0f ms/frame), loss %.2f\n", i, i == 0 ? " (warm-up)" : "",
                r.seconds, r.frames_per_second, 1e3 * r.seconds / double(frames),
                r.scene_losses.empty() ? 0.0 : r.scene_losses.front());
    if (i > 0) rates.push_back(r.frames_per_second);
  }
  std::sort(rates.begin(), rates.end());
  const double median = rates.empty() ? 0.0 : rates[rates.size() / 2];
  std::printf("pre-training: %.2f frames/s median (%.0f ms/frame)\n", median, median > 0 ? 1e3 / median : 0.0);
  return finite ? 0 : 1;
}

}  // namespace lightloc::bench
