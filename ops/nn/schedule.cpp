// OneCycleLR, reimplemented from PyTorch's documented phase formulas (two phases, cosine).
#include "ops/nn/schedule.h"

#include "base/error.h"

#include <cmath>
#include <numbers>
#include <string>

namespace lightloc::ops {

namespace {

// PyTorch's _annealing_cos: from `start` at pct 0 to `end` at pct 1 along half a cosine.
double annealCos(double start, double end, double pct) {
  return end + (start - end) / 2.0 * (std::cos(std::numbers::pi * pct) + 1.0);
}

}  // namespace

void validateOneCycle(const OneCycleConfig& c) {
  if (c.total_steps == 0) throw InputError("one-cycle schedule: 'total_steps' must be positive");
  if (!(c.max_lr > 0.0) || !std::isfinite(c.max_lr)) {
    throw InputError("one-cycle schedule: 'max_lr' must be a positive number, got " + std::to_string(c.max_lr));
  }
  if (!(c.pct_start >= 0.0 && c.pct_start <= 1.0)) {
    throw InputError("one-cycle schedule: 'pct_start' must be in [0, 1], got " + std::to_string(c.pct_start));
  }
  if (!(c.div_factor > 0.0) || !(c.final_div_factor > 0.0)) {
    throw InputError("one-cycle schedule: 'div_factor' and 'final_div_factor' must be positive");
  }
}

double oneCycleLr(const OneCycleConfig& c, uint64_t step) {
  validateOneCycle(c);
  if (step >= c.total_steps) {
    throw InputError("one-cycle schedule: 'step' " + std::to_string(step) +
                     " is outside [0, total_steps = " + std::to_string(c.total_steps) + ")");
  }
  const double initial_lr = c.max_lr / c.div_factor;
  const double min_lr = initial_lr / c.final_div_factor;
  const double total = static_cast<double>(c.total_steps);
  // Phase ends are float step indices, as in PyTorch: the peak is reached at pct_start*total - 1.
  const double warmup_end = c.pct_start * total - 1.0;
  const double last = total - 1.0;
  const double s = static_cast<double>(step);
  if (s <= warmup_end) {
    // A warm-up of length 0 (pct_start * total_steps == 1) makes PyTorch divide by zero; step 0 is
    // then the peak itself.
    return warmup_end > 0.0 ? annealCos(initial_lr, c.max_lr, s / warmup_end) : c.max_lr;
  }
  // Here warmup_end < s <= last, so the annealing phase has a positive length.
  return annealCos(c.max_lr, min_lr, (s - warmup_end) / (last - warmup_end));
}

}  // namespace lightloc::ops
