// Learning-rate schedules evaluated on the CPU (the optimizer reads the value from its
// hyper-parameter buffer, see ops/adamw.h).
#pragma once

#include <cstdint>

namespace lightloc::ops {

// torch.optim.lr_scheduler.OneCycleLR with anneal_strategy='cos', three_phase=False and
// cycle_momentum=False. The released LightLoc code uses max_lr 5e-3 and the defaults below.
struct OneCycleConfig {
  double max_lr = 5e-3;
  uint64_t total_steps = 0;
  double pct_start = 0.3;         // fraction of steps spent warming up
  double div_factor = 25.0;       // initial lr = max_lr / div_factor
  double final_div_factor = 1e4;  // final lr = initial lr / final_div_factor
};

// Throws InputError naming the field when `config` cannot describe a schedule (PyTorch's checks).
void validateOneCycle(const OneCycleConfig& config);

// The learning rate of optimizer step `step` (0-based, in [0, total_steps)), exactly as OneCycleLR
// computes it in double: cosine from max_lr/div_factor up to max_lr over steps
// [0, pct_start*total_steps - 1], then cosine down to the final lr at step total_steps - 1.
// Throws InputError when `step` is outside [0, total_steps) or the config is invalid.
double oneCycleLr(const OneCycleConfig& config, uint64_t step);

}  // namespace lightloc::ops
