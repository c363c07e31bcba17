// The LightLoc heads benchmark (lightloc-bench heads): the regression head's fused training step
// and its inference forward at the released widths, next to PyTorch CPU (tools/heads_torch.py).
#pragma once

#include <cstdint>
#include <string>

namespace lightloc::bench {

struct HeadsBenchOptions {
  uint64_t rows = 65536;     // voxel samples per step (the released batch)
  uint64_t classes = 25;     // k: C = 512 + k, H = 2C
  int steps = 2;             // timed steps after one warm-up, per implementation
  bool peer = true;          // run the PyTorch peer when /usr/bin/python3 can import torch
  std::string torch_script;  // default: tools/heads_torch.py next to the source tree
};

// Runs the benchmark and prints the figures; returns 1 when a result is not finite.
int runHeadsBench(const HeadsBenchOptions& options);

}  // namespace lightloc::bench
