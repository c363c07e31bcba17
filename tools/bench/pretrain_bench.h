// The pre-training benchmark (lightloc-bench pretrain): frames/s of backbone pre-training (forward
// and backward of the trainable encoder and a scene head, the clipped AdamW update) on one or more
// scenes, at the demo encoder's half width by default (docs/pretraining.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::bench {

struct PretrainBenchOptions {
  std::vector<std::string> manifests{"out/demo/scene/manifest.json"};  // one scene each
  uint32_t steps = 3;                                                  // timed steps after one warm-up step
  uint32_t frames_per_step = 4;                                        // frames per scene and step
  uint32_t voxels_per_frame = 256;
  bool full_width = false;  // the released widths instead of the demo encoder's
};

// Runs it and prints per-step and median figures; returns 1 when a loss is not finite.
int runPretrainBench(const PretrainBenchOptions& options);

}  // namespace lightloc::bench
