// Backbone pre-training (paper, supplementary A; ACE's recipe): one shared trainable encoder and
// one regression head per scene. Each step draws an augmented batch of frames per scene, runs it
// through the encoder, samples up to `voxels_per_frame` stride-8 voxels per frame and regresses
// their mean-centred world coordinates with that scene's head (L1). The encoder's gradients are
// ACCUMULATED over the heads (each head's batch is forward/backward on its own, so memory holds
// one scene at a time), then one AdamW update with global gradient clipping and a one-cycle
// learning rate moves the encoder and every head. What comes out is the scene-agnostic encoder.
//
// Every random draw of a step (frames, augmentation, voxels) is a function of (seed, step, scene,
// frame slot), so a run resumed from an epoch checkpoint is bit-identical to an uninterrupted one,
// and the frames a rank trains on do not depend on how many ranks there are.
//
// Data parallel (docs/scale-out.md): a step's work units are its (scene, frame slot) pairs in
// scene-major order; each rank takes a contiguous block (parallel::shareOf), scales its gradients
// by its share of each scene's sampled voxels (a small count allreduce per scene), and the
// gradients are summed with one allreduce over the host-staged flat vector; every rank then makes
// the same clipped AdamW update. With `deterministic_reduce` each unit is its own forward/backward
// and the units are folded in the global order (parallel::OrderedSum): bit-identical for any
// number of ranks. Frames are read ahead by a FramePrefetcher holding at most `prefetch_frames`.
#pragma once

#include "lightloc/data/sequence.h"
#include "lightloc/model/encoder.h"
#include "lightloc/model/frame_input.h"
#include "lightloc/model/regressor_head.h"
#include "lightloc/parallel/communicator.h"
#include "lightloc/train/frame_prefetch.h"
#include "lightloc/train/frame_screening.h"
#include "lightloc/train/gradient_staging.h"
#include "ops/adamw.h"
#include "ops/grad_clip.h"
#include "ops/nn/schedule.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace lightloc::train {

// One pre-training scene: its training traversals (frames with poses) and the point its world
// coordinates are centred on (that scene's head regresses in its own centred frame).
struct BackboneScene {
  std::string name;
  std::vector<data::Sequence> sequences;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  std::vector<SkippedFrame> skipped;  // set by BackboneTrainer: frames it cannot train on, left out
  // Frames over all sequences (skipped ones included).
  size_t frames() const;
};

// The mean sensor position of all frames of `sequences` (the training mean of section 3.6).
Eigen::Vector3d trainingMean(const std::vector<data::Sequence>& sequences);
// The training sequences of a manifest as a scene named after the manifest, centred on their
// trainingMean(); InputError naming the file when it has no training frame.
BackboneScene sceneFromManifest(const std::filesystem::path& manifest);

// Everything that fixes a pre-training run (stored in its checkpoints; a resume must match it).
struct BackboneConfig {
  model::EncoderConfig encoder;  // `trainable` is forced on
  model::VoxelConfig voxels;
  model::AugmentConfig augment;
  uint64_t head_blocks = 2;         // residual blocks of each head after res3 (released: 2)
  uint32_t frames_per_step = 4;     // frames per scene and step (the paper: 32)
  uint32_t voxels_per_frame = 256;  // sampled stride-8 voxels per frame
  uint32_t epochs = 10;
  // Steps per epoch; 0: the largest scene's frames / frames_per_step (every frame once per epoch).
  uint32_t steps_per_epoch = 0;
  float max_grad_norm = 1.0f;
  ops::AdamWConfig adamw;
  double max_lr = 1e-3;  // one-cycle peak (the encoder has no normalisation: lower than the heads' 5e-3)
  uint64_t seed = 1;

  // InputError naming the field for a zero count or a bad learning rate.
  void validate() const;
  nlohmann::json toJson() const;
};

// How a trainer takes part in a data-parallel job (not part of the checkpointed config: a run may
// resume with another number of ranks or another reduction).
struct BackboneParallel {
  parallel::Communicator* comm = nullptr;  // the job (not owned); null = this process alone
  bool deterministic_reduce = false;       // per-unit passes folded in a fixed order (bit-reproducible)
  uint32_t prefetch_frames = 8;            // frames read ahead (memory: this many frames + one batch)
};

// What one step did (passed to the progress callback).
struct BackboneStepReport {
  uint32_t epoch = 0;          // 0-based
  uint64_t step_in_epoch = 0;  // 0-based
  uint64_t steps_per_epoch = 0;
  uint64_t global_step = 0;  // 0-based
  uint64_t total_steps = 0;
  std::vector<double> scene_losses;  // mean L1 per scene, before the update
  double lr = 0.0;
  double grad_norm = 0.0;          // global norm before clipping
  double seconds = 0.0;            // wall time of the step
  double frames_per_second = 0.0;  // frames of all scenes / seconds
  // Parts of `seconds` on this rank: forward/backward on the device (frame loads included),
  // gradient download and upload, and the exchanges (count allreduces, gradient allreduce or
  // ordered fold, waiting for slower ranks included). The update is the rest.
  double compute_seconds = 0.0, staging_seconds = 0.0, reduce_seconds = 0.0;
  uint64_t local_frames = 0;  // frames this rank trained on
};

// One finished epoch (kept in checkpoints, written to the JSON log).
struct BackboneEpochLog {
  uint32_t epoch = 0;
  std::vector<double> scene_losses;  // mean over the epoch's steps
  double seconds = 0.0;              // training time of the epoch
  uint64_t frames = 0;
  // Rank 0's step time split over the epoch (BackboneStepReport's parts, summed; 0 alone).
  double compute_seconds = 0.0, staging_seconds = 0.0, reduce_seconds = 0.0;
  int ranks = 1;
  nlohmann::json toJson() const;
};

class BackboneTrainer {
 public:
  // Builds the trainable encoder (config.encoder, seed config.encoder.seed) and one head per
  // scene (C = encoder out channels, H = 2C), the optimizer and the clipper. InputError for no
  // scene, an empty scene or a bad config. Scenes are copied (sequences are light metadata).
  // Every frame is loaded once first: unusable ones are skipped (warned, listed in the scene's
  // `skipped`, its mean taken over the rest), too many refuse the scene (frame_screening.h).
  BackboneTrainer(rt::Context& context, std::vector<BackboneScene> scenes, const BackboneConfig& config,
                  const BackboneParallel& parallel = {});
  ~BackboneTrainer();

  const BackboneConfig& config() const { return config_; }
  model::Encoder& encoder() { return *encoder_; }
  model::RegressorHead& head(size_t scene) { return *heads_.at(scene); }
  size_t scenes() const { return scenes_.size(); }
  // Scene `i` as trained: its skipped frames and the mean of its usable ones.
  const BackboneScene& scene(size_t i) const { return scenes_.at(i); }
  uint64_t stepsPerEpoch() const { return steps_per_epoch_; }
  uint64_t totalSteps() const { return steps_per_epoch_ * config_.epochs; }
  uint64_t stepsDone() const { return steps_done_; }
  uint32_t epochsDone() const { return static_cast<uint32_t>(steps_done_ / steps_per_epoch_); }
  const std::vector<BackboneEpochLog>& history() const { return history_; }

  // Forward and backward of scene `scene`'s whole batch of step `global_step` in this process
  // (submitted and waited): the head's gradients are overwritten, the encoder's overwritten or,
  // with `accumulate`, added to. Returns the batch's mean L1 loss. No parameter changes.
  double accumulateScene(size_t scene, uint64_t global_step, bool accumulate);
  // One AdamW update of the encoder and every head from the gradients now held, clipped to
  // max_grad_norm, at the one-cycle learning rate of `global_step`; returns the norm before clipping.
  double applyUpdate(uint64_t global_step);
  // The next step: this rank's share of every scene's batch, the exchange, then applyUpdate.
  BackboneStepReport step();
  // This process's rank and the job's size.
  int rank() const { return comm_->rank(); }
  int ranks() const { return comm_->size(); }
  // The most frames the read-ahead held at once so far.
  size_t peakPrefetchedFrames() const { return peak_prefetched_; }

  using StepCallback = std::function<void(const BackboneStepReport&)>;
  using EpochCallback = std::function<void(const BackboneEpochLog&)>;
  // Runs the remaining epochs; after each, rank 0 writes `checkpoint` atomically (unless empty) and
  // every rank calls on_epoch. `stop_after_epochs` (tests) returns early once that many epochs are done.
  void train(const std::filesystem::path& checkpoint, const StepCallback& on_step = {},
             const EpochCallback& on_epoch = {}, uint32_t stop_after_epochs = 0);

  // Writes encoder, heads, optimizer moments, steps done, history and config (atomic, CRC).
  void saveCheckpoint(const std::filesystem::path& path);
  // Restores a checkpoint of this configuration and these scenes; InputError naming the file for a
  // corrupt or truncated file, another kind, another config or other scenes.
  void loadCheckpoint(const std::filesystem::path& path);
  // Writes the scene-agnostic encoder (model::saveEncoder) with a training summary in its metadata.
  void saveEncoderFile(const std::filesystem::path& path, double training_seconds);

 private:
  // The frames of scene `scene` in step `global_step` (indices into the scene's flattened frames).
  std::vector<size_t> drawFrames(size_t scene, uint64_t global_step) const;
  // The shuffled frame order of scene `scene` in epoch `epoch`.
  std::vector<size_t> epochOrder(size_t scene, uint64_t epoch) const;
  // Forward/backward of slots [first, end) of scene `scene` in step `global_step`: loss, backward
  // with the gradient scaled by rowScale(local rows) (which may exchange counts). Returns the
  // batch's mean loss (unscaled) and its sampled rows.
  std::pair<double, uint64_t> runBatch(size_t scene, uint64_t global_step, uint32_t first, uint32_t end,
                                       bool accumulate, const std::function<double(uint64_t)>& row_scale);
  // The points of slot `slot` of scene `scene` in step `global_step`, from the read-ahead (restarted
  // there when the order moved, e.g. after a resume) and the frame's (sequence, frame).
  std::pair<std::pair<size_t, size_t>, data::PointCloud> takeFrame(size_t scene, uint64_t global_step, uint32_t slot);
  // Starts the read-ahead at unit `unit` of step `global_step` of this rank's order.
  void startPrefetch(uint64_t global_step, uint64_t unit);
  // A step in one process without exchange (the original path: one batch per scene).
  void localStep(BackboneStepReport& r);
  // A step of a job of several ranks, or with deterministic_reduce.
  void sharedStep(BackboneStepReport& r);

  rt::Context& context_;
  std::vector<BackboneScene> scenes_;
  std::vector<std::vector<std::pair<size_t, size_t>>> frame_index_;  // per scene: (sequence, frame)
  BackboneConfig config_;
  uint64_t steps_per_epoch_ = 0;
  std::unique_ptr<model::Encoder> encoder_;
  std::vector<std::unique_ptr<model::RegressorHead>> heads_;
  std::vector<ops::Tensor> values_, grads_;  // encoder then heads, in parameter order
  std::unique_ptr<ops::GradientClipper> clipper_;
  std::unique_ptr<ops::AdamW> optimizer_;
  std::vector<ops::Tensor> scene_loss_;  // 1 x 1 per scene
  uint64_t steps_done_ = 0;
  std::vector<BackboneEpochLog> history_;
  std::unique_ptr<parallel::Communicator> own_comm_;
  parallel::Communicator* comm_ = nullptr;
  BackboneParallel parallel_;
  std::unique_ptr<GradientStaging> staging_;
  std::vector<size_t> head_tensor_begin_;  // per head, its first tensor in grads_; then grads_.size()
  std::unique_ptr<FramePrefetcher> prefetch_;
  uint64_t prefetch_next_key_ = 0;
  size_t peak_prefetched_ = 0;
};

}  // namespace lightloc::train
