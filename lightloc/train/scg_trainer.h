// Sample classification guidance (SCG) training, released recipe 4.2: the classification head
// learns the K-means cluster of each frame from the feature buffer of pooled, augmented encoder
// features; a fresh permutation per epoch, batches of 512 (last incomplete batch dropped),
// cross-entropy with label smoothing 0.1, AdamW (wd 0.01) under the one-cycle schedule, no clipping.
#pragma once

#include "lightloc/model/classifier_head.h"
#include "lightloc/train/row_store.h"
#include "ops/adamw.h"
#include "ops/nn/schedule.h"

#include <cstdint>
#include <memory>
#include <vector>

namespace lightloc::train {

struct ScgConfig {
  uint32_t epochs = 50;
  uint32_t batch = 512;  // clamped to the buffer size for small buffers
  double max_lr = 5e-3;
  float label_smoothing = 0.1f;
  ops::AdamWConfig adamw;  // weight decay 0.01
  uint64_t seed = 2089 + 1023;
};

// What one epoch did.
struct ScgEpoch {
  uint32_t epoch = 0;
  uint64_t steps = 0;
  double loss = 0.0;      // mean over the epoch's steps
  double accuracy = 0.0;  // share of correctly classified buffer rows seen in the epoch
  double lr_end = 0.0;
  double seconds = 0.0;
};

class ScgTrainer {
 public:
  // Trains `head` (not owned) on `buffer` rows with labels[row] in [0, classes). InputError for an
  // empty buffer or a bad label.
  ScgTrainer(rt::Context& context, model::ClassifierHead& head, const RowStore& buffer, std::vector<int32_t> labels,
             const ScgConfig& config);
  // The same recipe for any classification module (not owned) with `classes` outputs, e.g. the
  // level-2 head of the hierarchical classification on a buffer of [level-1 probabilities | feature].
  ScgTrainer(rt::Context& context, ops::Module& head, uint64_t classes, const RowStore& buffer,
             std::vector<int32_t> labels, const ScgConfig& config);
  uint64_t stepsPerEpoch() const { return steps_per_epoch_; }
  uint32_t batch() const { return batch_; }
  // Runs epoch `epoch` (deterministic from the seed and the epoch number, so a resumed run repeats
  // the same batches); `step_done(step, total)` reports progress.
  ScgEpoch runEpoch(uint32_t epoch, const std::function<void(uint64_t, uint64_t, double)>& step_done = {});
  ops::AdamW& optimizer() { return *optimizer_; }
  uint64_t stepsDone() const { return steps_; }
  void setStepsDone(uint64_t steps) { steps_ = steps; }

 private:
  rt::Context& context_;
  ops::Module& head_;
  const RowStore& buffer_;
  std::vector<int32_t> labels_;
  ScgConfig config_;
  uint32_t batch_ = 0;
  uint64_t steps_per_epoch_ = 0;
  ops::OneCycleConfig schedule_;
  std::unique_ptr<ops::AdamW> optimizer_;
  ops::Tensor x_, labels_dev_, loss_, correct_, grad_logits_, random_key_;
  uint64_t steps_ = 0;
};

}  // namespace lightloc::train
