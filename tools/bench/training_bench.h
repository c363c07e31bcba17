// The training benchmark (lightloc-bench training): frames/s of the SCG feature-buffer fill (the
// frozen encoder's passes), of SCG classifier steps and of SCR regressor steps at full width, on
// the first frames of a manifest (default: the simulated default scene written by `make demo`).
#pragma once

#include <cstdint>
#include <string>

namespace lightloc::bench {

struct TrainingBenchOptions {
  std::string manifest = "out/demo/scene/manifest.json";
  uint32_t frames = 16;    // training frames encoded
  uint32_t scr_steps = 3;  // timed SCR steps
  uint32_t frames_per_step = 16;
  bool half_width = false;  // the demo encoder's widths instead of the released ones
};

// Runs it and prints the figures; returns 1 when a loss is not finite.
int runTrainingBench(const TrainingBenchOptions& options);

}  // namespace lightloc::bench
