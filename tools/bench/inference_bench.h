// Inference per frame at full (or half) width on the chosen device: voxelize (with every map the
// encoder needs), encoder, heads and solver in ms, frames/s and Vulkan submits per frame, for a
// model with seeded random weights on a synthetic street frame (or a KITTI .bin scan). The timing
// of a deployed model on that device: the weights do not change the work, only the solver's.
#pragma once

#include <cstdint>
#include <string>

namespace lightloc::bench {

struct InferenceBenchOptions {
  bool half_width = false;  // the demo encoder's widths (16 ... 256) instead of the released ones
  uint32_t frames = 8;      // timed frames after one warm-up frame
  uint32_t classes = 25;    // k (SCG classes)
  std::string scan;         // KITTI .bin; "" = the synthetic street frame
};

// Prints the table; returns 0.
int runInferenceBench(const InferenceBenchOptions& options);

}  // namespace lightloc::bench
