// Scene coordinate regression (SCR) training, released recipe 4.3 with RSD (4.4, as intended):
// per step B frames (256) and 256 voxels sampled PER FRAME from the descriptor cache, input =
// [L2-normalised classifier logits of the frame + N(0, 0.1^2) | descriptor], L1 loss, gradient
// clipping at 1.0 on the true fp32 gradients, AdamW + one-cycle. With RSD the schedule position of
// epoch e starts at e/E of the cycle even though pruned epochs are shorter (as released).
#pragma once

#include "lightloc/model/lightloc_model.h"
#include "lightloc/parallel/communicator.h"
#include "lightloc/train/rsd.h"
#include "lightloc/train/scr_step.h"
#include "lightloc/train/training_features.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace lightloc::train {

struct ScrConfig {
  uint32_t epochs = 25;
  uint32_t frames_per_step = 256;
  uint32_t voxels_per_frame = 256;
  float noise_sigma = 0.1f;
  double max_lr = 5e-3;
  float max_grad_norm = 1.0f;
  ops::AdamWConfig adamw;
  RsdConfig rsd;  // epochs are taken from `epochs`
  uint64_t seed = 2089 + 4095;
};

// Frames per work unit of a step split over ranks (the default of ScrParallel::unit_frames).
constexpr uint32_t kScrUnitFrames = 32;

// How SCR takes part in a data-parallel job (docs/scale-out.md). A step's frames are split into
// units of `unit_frames` frames; each rank trains its contiguous block of units, the gradients
// (and loss and RSD medians) are summed over ranks in one allreduce, every rank makes the same update.
// With deterministic_reduce every unit is its own pass, folded in unit order: bit-identical for any
// number of ranks.
struct ScrParallel {
  parallel::Communicator* comm = nullptr;  // the job (not owned); null = this process alone
  bool deterministic_reduce = false;
  // Frames per unit: the grain of the split and, with deterministic_reduce, of the passes (the
  // result depends on it, not on the number of ranks).
  uint32_t unit_frames = kScrUnitFrames;
};

// What one epoch did.
struct ScrEpoch {
  uint32_t epoch = 0;
  uint64_t steps = 0;
  uint64_t frames = 0;  // frames trained on (RSD may prune)
  uint64_t rows = 0;    // voxel samples
  double loss = 0.0;    // mean L1 in metres over the epoch's samples
  double lr_end = 0.0;
  double seconds = 0.0;
  std::string rsd_message;  // non-empty when RSD changed the frame set at this epoch
  // Parts of `seconds` on this rank in a job of several ranks (0 alone): gradient download and
  // upload, and the exchanges (waiting for slower ranks included).
  double staging_seconds = 0.0, reduce_seconds = 0.0;
};

class ScrTrainer {
 public:
  // Trains model.regressor() (model and features not owned); `frame_labels` holds the K-means
  // cluster of every training frame (RSD stratifies by it).
  ScrTrainer(rt::Context& context, model::LightLocModel& model, const TrainingFeatures& features,
             std::vector<int32_t> frame_labels, const ScrConfig& config, const ScrParallel& parallel = {});
  ~ScrTrainer();
  // Runs the (trained, frozen) classifier over the SCG buffer to get every cached pass's class
  // feature (zeros when the model has no class guidance); call once before the first epoch.
  void computeClassFeatures();
  // Runs epoch `epoch`; `step_done(step, steps, loss)` reports progress.
  ScrEpoch runEpoch(uint32_t epoch, const std::function<void(uint64_t, uint64_t, double)>& step_done = {});
  uint64_t nominalStepsPerEpoch() const { return nominal_steps_; }
  // Steps of epochs [first, epochs) under the RSD schedule's kept shares (for progress and ETA).
  uint64_t estimatedSteps(uint32_t first_epoch) const;
  RsdSampler& rsd() { return *rsd_; }
  ScrTrainStep& step() { return *step_; }

 private:
  // One step's samples: the frames' cached passes (ordered by descriptor chunk), their rows, the
  // pooled row of each sample's frame and the per-frame row offsets.
  struct Batch {
    std::vector<const CachedFrame*> entries;
    std::vector<uint64_t> rows;
    std::vector<int32_t> row_class, offsets{0};
  };
  // Draws step `step`'s batch over `frames` from `rng` (the same on every rank).
  Batch drawBatch(uint64_t step, const std::vector<uint32_t>& frames, std::mt19937_64& rng) const;
  // Records the input of entries [first, end) of `batch` (gather, class features, noise drawn as
  // for those rows of the whole batch) and the forward/backward with `gradient_scale`.
  void recordEntries(rt::Stream& stream, const Batch& batch, size_t first, size_t end, float gradient_scale);
  // Records the per-frame medians of the row losses of the entries just recorded.
  void recordMedians(rt::Stream& stream, const Batch& batch, size_t first, size_t end);
  // A step of a job of several ranks (or deterministic): this rank's units, the exchange, the
  // update. Fills `medians` (one per entry) when `recording`.
  ScrStepResult sharedStep(rt::Stream& stream, const Batch& batch, double lr, bool recording,
                           std::vector<float>& medians, ScrEpoch& epoch);

  rt::Context& context_;
  model::LightLocModel& model_;
  const TrainingFeatures& features_;
  ScrConfig config_;
  uint64_t nominal_steps_ = 0;
  std::unique_ptr<RsdSampler> rsd_;
  std::unique_ptr<ScrTrainStep> step_;
  ops::Tensor class_features_;  // SCG buffer rows x k
  ops::Tensor desc_, target_, row_class_, input_, offsets_, medians_, noise_key_;
  std::unique_ptr<parallel::Communicator> own_comm_;
  parallel::Communicator* comm_ = nullptr;
  bool deterministic_reduce_ = false;
  uint32_t unit_frames_ = kScrUnitFrames;
};

}  // namespace lightloc::train
