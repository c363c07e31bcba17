// One training step of the LightLoc regression head (scene-coordinate regression), recorded into a
// single stream and submitted once: forward, L1 loss (mean over rows of |dx| + |dy| + |dz|),
// backward, global gradient-norm clipping on the true fp32 gradients, and AdamW whose learning rate
// comes from the one-cycle schedule through the optimizer's hyper-parameter buffer, so the
// recorded commands do not depend on the step (released recipe: docs in the reference, 4.3).
// The head's parameters are packed into one ParameterArena (ops/nn/parameter_arena.h), so clipping
// and AdamW see one flat gradient and one flat value tensor: 3 dispatches per step on every device
// (norm, finish, update) instead of one or more per parameter tensor.
#pragma once

#include "lightloc/model/regressor_head.h"
#include "ops/adamw.h"
#include "ops/grad_clip.h"
#include "ops/nn/parameter_arena.h"
#include "ops/nn/schedule.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <memory>
#include <optional>

namespace lightloc::train {

// Optimisation settings of the regression head (released: clip 1.0, AdamW wd 0.01, OneCycle 5e-3).
struct ScrStepConfig {
  float max_grad_norm = 1.0f;
  ops::AdamWConfig adamw;
  ops::OneCycleConfig schedule;  // total_steps must be set
};

// What one step reports (read back after its single submit).
struct ScrStepResult {
  double loss = 0.0;       // mean L1 loss of the batch before the update
  double grad_norm = 0.0;  // global gradient norm before clipping
  double lr = 0.0;         // learning rate used by this step
  size_t dispatches = 0;   // dispatches recorded for the step (Stream::pendingDispatches before submit)
};

class ScrTrainStep {
 public:
  // Trains `head` (not owned; must outlive this object). Packs the head's parameters into a
  // ParameterArena (the head's Parameters then view it; an earlier ScrTrainStep on the same head
  // must not be used afterwards) and allocates the optimizer state, the clipper and the loss
  // buffers. InputError when the schedule or AdamW config is invalid.
  ScrTrainStep(rt::Context& context, model::RegressorHead& head, const ScrStepConfig& config);

  // Records one whole step for inputs x (N x C) and targets (N x 3) into `stream`; no submit.
  // The hyper-parameters of the step must have been set (run() does both).
  void record(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target);
  // The first half of record(): forward, loss and backward (every gradient overwritten), the loss
  // gradient multiplied by `gradient_scale` (a rank's share of a batch split over ranks).
  void recordGradients(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target,
                       float gradient_scale = 1.0f);
  // The second half: clipping and the AdamW update from the gradients now in the arena.
  void recordUpdate(rt::Stream& stream);
  // Sets the learning rate of the next step to the schedule's value at `schedule_step` (the step
  // count by default; RSD epochs map their shorter epochs onto the nominal schedule) and returns it.
  double setLearningRate(uint64_t schedule_step);
  // After the submit of a recorded step: counts it and reads back its loss (unless the caller has
  // the batch's loss, e.g. summed over ranks) and gradient norm.
  ScrStepResult collect(double lr, std::optional<double> loss = std::nullopt);
  // Sets the learning rate of the next schedule step, records the step and submits it once.
  ScrStepResult run(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target);
  // Per-row L1 losses of the last recorded step (1 x rows; RSD takes per-frame medians of it).
  const ops::Tensor& rowLoss() const { return row_loss_; }
  // The optimizer of the flat arena: one moment tensor each (training checkpoints save them).
  ops::AdamW& optimizer() { return *optimizer_; }
  // The flat parameter and gradient tensors the head's Parameters view.
  const ops::ParameterArena& arena() const { return *arena_; }
  // Restores the step count after a resume (the optimizer moments are restored by the caller).
  void setStepsDone(uint64_t steps) { steps_ = steps; }

  // Optimizer steps taken so far.
  uint64_t stepsDone() const { return steps_; }
  const ops::Tensor& meanLoss() const { return mean_loss_; }

 private:
  rt::Context& context_;
  model::RegressorHead& head_;
  ScrStepConfig config_;
  std::unique_ptr<ops::ParameterArena> arena_;
  std::unique_ptr<ops::GradientClipper> clipper_;
  std::unique_ptr<ops::AdamW> optimizer_;
  ops::Tensor row_loss_, mean_loss_, grad_pred_;
  uint64_t steps_ = 0;
};

}  // namespace lightloc::train
