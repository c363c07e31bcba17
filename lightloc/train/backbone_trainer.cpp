// The multi-head backbone pre-training loop: batch drawing, per-scene forward/backward with
// gradients accumulated into the shared encoder, and the single clipped AdamW update.
#include "lightloc/train/backbone_trainer.h"

#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "ops/elementwise.h"
#include "ops/gather.h"
#include "ops/l1_loss.h"
#include "ops/nn/module.h"
#include "ops/sparse/coordinate_manager.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

namespace lightloc::train {

namespace {

// splitmix64 finaliser: decorrelates the seeds derived from (seed, step, scene).
uint64_t mix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

uint64_t streamSeed(uint64_t seed, uint64_t a, uint64_t b, uint64_t purpose) {
  return mix(mix(mix(mix(seed) ^ a) ^ b) ^ purpose);
}

enum Purpose : uint64_t { kPermutation = 1, kAugmentation = 2, kVoxels = 3 };

}  // namespace

size_t BackboneScene::frames() const {
  size_t n = 0;
  for (const data::Sequence& s : sequences) n += s.size();
  return n;
}

Eigen::Vector3d trainingMean(const std::vector<data::Sequence>& sequences) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  size_t n = 0;
  for (const data::Sequence& s : sequences) {
    for (const data::FrameInfo& f : s.frames()) sum += f.sensor_to_world.translation();
    n += s.size();
  }
  if (n == 0) throw InputError("training mean: no training frame");
  return sum / double(n);
}

BackboneScene sceneFromManifest(const std::filesystem::path& manifest_file) {
  const data::Manifest manifest = data::readManifest(manifest_file);
  BackboneScene scene;
  scene.name = manifest.name;
  scene.sequences = data::openSequences(manifest.train);
  if (scene.frames() == 0) throw InputError(manifest_file.string() + ": train: no training frame");
  scene.mean = trainingMean(scene.sequences);
  return scene;
}

void BackboneConfig::validate() const {
  if (frames_per_step == 0) throw InputError("backbone config: frames_per_step must be positive");
  if (voxels_per_frame == 0) throw InputError("backbone config: voxels_per_frame must be positive");
  if (epochs == 0) throw InputError("backbone config: epochs must be positive");
  if (head_blocks == 0) throw InputError("backbone config: head_blocks must be positive");
  if (!(max_lr > 0.0) || !std::isfinite(max_lr)) throw InputError("backbone config: max_lr must be positive");
  if (!(max_grad_norm > 0.0f)) throw InputError("backbone config: max_grad_norm must be positive");
  if (!(voxels.voxel_size > 0.0f)) throw InputError("backbone config: voxel_size must be positive");
  ops::validateAdamW(adamw);
  encoderLayers(encoder);  // checks the widths
}

nlohmann::json BackboneConfig::toJson() const {
  nlohmann::json j = {
      {"conv_planes", encoder.conv_planes},
      {"in_channels", encoder.in_channels},
      {"encoder_seed", encoder.seed},
      {"voxel_size", voxels.voxel_size},
      {"flip_z", voxels.flip_z},
      {"augment",
       {{"enabled", augment.enabled},
        {"yaw_deg", augment.yaw_deg},
        {"yaw_probability", augment.yaw_probability},
        {"shift_m", augment.shift_m},
        {"shift_probability", augment.shift_probability}}},
      {"head_blocks", head_blocks},
      {"frames_per_step", frames_per_step},
      {"voxels_per_frame", voxels_per_frame},
      {"epochs", epochs},
      {"steps_per_epoch", steps_per_epoch},
      {"max_grad_norm", max_grad_norm},
      {"adamw",
       {{"beta1", adamw.beta1}, {"beta2", adamw.beta2}, {"eps", adamw.eps}, {"weight_decay", adamw.weight_decay}}},
      {"max_lr", max_lr},
      {"seed", seed}};
  // Only a non-default initialisation is recorded, so checkpoints written before the option resume.
  if (encoder.init == model::EncoderInit::kHeNormal) j["encoder_init"] = "he";
  return j;
}

nlohmann::json BackboneEpochLog::toJson() const {
  nlohmann::json j = {{"epoch", epoch}, {"scene_losses", scene_losses}, {"seconds", seconds}, {"frames", frames}};
  if (ranks > 1) {
    j["ranks"] = ranks;
    j["step_parts_seconds"] = {{"compute", compute_seconds},
                               {"staging", staging_seconds},
                               {"exchange", reduce_seconds},
                               {"update", seconds - compute_seconds - staging_seconds - reduce_seconds}};
  }
  return j;
}

BackboneTrainer::BackboneTrainer(rt::Context& context, std::vector<BackboneScene> scenes, const BackboneConfig& config,
                                 const BackboneParallel& parallel)
    : context_(context), scenes_(std::move(scenes)), config_(config), parallel_(parallel) {
  if (parallel_.comm) {
    comm_ = parallel_.comm;
  } else {
    own_comm_ = parallel::makeLocalCommunicator();
    comm_ = own_comm_.get();
  }
  if (parallel_.prefetch_frames == 0) throw InputError("backbone trainer: prefetch_frames must be positive");
  config_.encoder.trainable = true;
  config_.validate();
  if (scenes_.empty()) throw InputError("backbone trainer: no scene");
  size_t largest = 0;
  const FrameScreeningLimits limits{config_.voxels.voxel_size, config_.augment.enabled ? config_.augment.shift_m : 0.0};
  for (BackboneScene& scene : scenes_) {
    if (scene.frames() == 0) throw InputError("backbone trainer: scene '" + scene.name + "' has no frame");
    scene.skipped = screenTrainingFrames(scene.sequences, limits, "train-backbone: scene '" + scene.name + "'");
    auto& index = frame_index_.emplace_back();
    size_t next = 0;  // skipped frames are in (sequence, frame) order
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t s = 0; s < scene.sequences.size(); ++s) {
      for (size_t f = 0; f < scene.sequences[s].size(); ++f) {
        if (next < scene.skipped.size() && scene.skipped[next].sequence == s && scene.skipped[next].index == f) {
          ++next;
          continue;
        }
        index.emplace_back(s, f);
        sum += scene.sequences[s].frame(f).sensor_to_world.translation();
      }
    }
    if (!scene.skipped.empty()) scene.mean = sum / double(index.size());  // the mean of the frames trained
    largest = std::max(largest, index.size());
  }
  steps_per_epoch_ = config_.steps_per_epoch
                         ? config_.steps_per_epoch
                         : std::max<uint64_t>(1, (largest + config_.frames_per_step - 1) / config_.frames_per_step);

  encoder_ = std::make_unique<model::Encoder>(context, config_.encoder);
  model::RegressorHeadConfig head;
  head.channels = encoder_->outChannels();
  head.hidden = 2 * head.channels;
  head.head_blocks = config_.head_blocks;
  for (size_t s = 0; s < scenes_.size(); ++s) {
    head.seed = mix(config_.seed + s + 1);
    heads_.push_back(std::make_unique<model::RegressorHead>(context, head));
    scene_loss_.emplace_back(context, "backbone.loss." + std::to_string(s), 1, 1);
  }
  std::vector<ops::Parameter*> params = ops::parameters(*encoder_);
  for (auto& h : heads_) {
    const std::vector<ops::Parameter*> p = ops::parameters(*h);
    head_tensor_begin_.push_back(params.size());
    params.insert(params.end(), p.begin(), p.end());
  }
  for (ops::Parameter* p : params) {
    values_.push_back(p->value);  // shares the parameter's buffer
    grads_.push_back(p->grad);
  }
  clipper_ = std::make_unique<ops::GradientClipper>(context, grads_, config_.max_grad_norm);
  optimizer_ = std::make_unique<ops::AdamW>(context, values_, grads_, config_.adamw);
  head_tensor_begin_.push_back(params.size());
  staging_ = std::make_unique<GradientStaging>(grads_);
}

BackboneTrainer::~BackboneTrainer() = default;

std::vector<size_t> BackboneTrainer::epochOrder(size_t scene, uint64_t epoch) const {
  std::vector<size_t> order(frame_index_.at(scene).size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::mt19937_64 rng(streamSeed(config_.seed, epoch, scene, kPermutation));
  std::shuffle(order.begin(), order.end(), rng);
  return order;
}

std::vector<size_t> BackboneTrainer::drawFrames(size_t scene, uint64_t global_step) const {
  // A fresh permutation per epoch and scene; a scene smaller than the epoch wraps around it.
  const uint64_t k = global_step % steps_per_epoch_;
  const std::vector<size_t> order = epochOrder(scene, global_step / steps_per_epoch_);
  std::vector<size_t> frames;
  for (uint64_t j = 0; j < config_.frames_per_step; ++j)
    frames.push_back(order[(k * config_.frames_per_step + j) % order.size()]);
  return frames;
}

double BackboneTrainer::accumulateScene(size_t scene, uint64_t global_step, bool accumulate) {
  return runBatch(scene, global_step, 0, config_.frames_per_step, accumulate, {}).first;
}

std::pair<double, uint64_t> BackboneTrainer::runBatch(size_t scene, uint64_t global_step, uint32_t first, uint32_t end,
                                                      bool accumulate,
                                                      const std::function<double(uint64_t)>& row_scale) {
  const BackboneScene& sc = scenes_.at(scene);
  // One augmentation stream per (step, scene), drawn in slot order: a rank starting at a later
  // slot replays the draws before it, so every slot gets the draw one process would give it.
  std::mt19937_64 aug_rng(streamSeed(config_.seed, global_step, scene, kAugmentation));
  for (uint32_t j = 0; j < first; ++j) model::drawAugmentation(config_.augment, aug_rng);
  model::FrameBatch batch;
  for (uint32_t j = first; j < end; ++j) {
    const auto [where, cloud] = takeFrame(scene, global_step, j);
    const auto [seq, frame] = where;
    const model::Augmentation aug = model::drawAugmentation(config_.augment, aug_rng);
    batch.add(cloud.points, &sc.sequences[seq].frame(frame).sensor_to_world, sc.mean, aug, config_.voxels,
              sc.name + ": " + sc.sequences[seq].name() + " frame " + std::to_string(frame));
  }

  ops::sparse::CoordinateManager manager(context_);  // per batch: its caches grow with the maps
  rt::Stream stream(context_);
  const model::EncodedBatch encoded = model::encodeBatch(stream, manager, *encoder_, batch, config_.voxels);
  // Up to voxels_per_frame distinct voxels of each frame, as the released sampler does per frame;
  // each slot has its own stream, so the draw does not depend on the other frames of the batch.
  std::vector<int32_t> rows;
  for (size_t f = 0; f + 1 < encoded.frame_offsets.size(); ++f) {
    std::mt19937_64 voxel_rng(streamSeed(config_.seed, global_step, (scene << 20) + first + f, kVoxels));
    std::vector<int32_t> frame_rows(encoded.frame_offsets[f + 1] - encoded.frame_offsets[f]);
    std::iota(frame_rows.begin(), frame_rows.end(), static_cast<int32_t>(encoded.frame_offsets[f]));
    const size_t take = std::min<size_t>(frame_rows.size(), config_.voxels_per_frame);
    for (size_t i = 0; i < take; ++i) {
      std::uniform_int_distribution<size_t> pick(i, frame_rows.size() - 1);
      std::swap(frame_rows[i], frame_rows[pick(voxel_rng)]);
    }
    rows.insert(rows.end(), frame_rows.begin(), frame_rows.begin() + long(take));
  }
  // The maps are built: the rows are known before the encoder runs, so a count exchange here
  // overlaps nothing but costs no submit.
  const double scale = row_scale ? row_scale(rows.size()) : 1.0;
  const uint64_t total_rows = encoded.descriptors.rows(), channels = encoder_->outChannels();
  const ops::GatherIndex index = ops::GatherIndex::build(context_, "backbone.samples", rows, total_rows);
  ops::Tensor x(context_, "backbone.x", rows.size(), channels);
  ops::Tensor target(context_, "backbone.target", rows.size(), 3);
  ops::Tensor row_loss(context_, "backbone.row_loss", 1, rows.size());
  ops::Tensor grad_pred(context_, "backbone.grad_pred", rows.size(), 3);
  ops::Tensor d_descriptors(context_, "backbone.d_descriptors", total_rows, channels);
  ops::gatherRows(stream, encoded.descriptors.features, index, x);
  ops::gatherRows(stream, encoded.world_points, index, target);
  model::RegressorHead& head = *heads_[scene];
  const ops::Tensor& pred = head.forward(stream, x, {true, nullptr});
  ops::l1Loss(stream, pred, target, row_loss, scene_loss_[scene], &grad_pred);
  // This rank's rows are a share of the scene's: d(global mean)/d(row) = sign / (all rows).
  if (scale != 1.0) ops::scale(stream, grad_pred, static_cast<float>(scale), grad_pred);
  const ops::Tensor* dx = head.backward(stream, grad_pred, {true, false});
  // Unsampled voxels get zero gradient.
  ops::scatterAddRows(stream, *dx, index, d_descriptors, false);
  encoder_->backwardSparse(stream, manager, d_descriptors, {false, accumulate});
  stream.submitAndWait();
  return {scene_loss_[scene].download()[0], rows.size()};
}

double BackboneTrainer::applyUpdate(uint64_t global_step) {
  const ops::OneCycleConfig schedule{config_.max_lr, totalSteps()};
  optimizer_->setStep(global_step + 1, static_cast<float>(ops::oneCycleLr(schedule, global_step)));
  rt::Stream stream(context_);
  clipper_->recordNorm(stream);
  optimizer_->record(stream, &clipper_->state());  // the clip factor is fused into the update
  stream.submitAndWait();
  return clipper_->state().download()[0];
}

void BackboneTrainer::train(const std::filesystem::path& checkpoint, const StepCallback& on_step,
                            const EpochCallback& on_epoch, uint32_t stop_after_epochs) {
  while (steps_done_ < totalSteps() && (stop_after_epochs == 0 || epochsDone() < stop_after_epochs)) {
    BackboneEpochLog log;
    log.epoch = epochsDone();
    log.ranks = comm_->size();
    log.scene_losses.assign(scenes_.size(), 0.0);
    do {
      const BackboneStepReport r = step();
      for (size_t s = 0; s < scenes_.size(); ++s) log.scene_losses[s] += r.scene_losses[s] / double(steps_per_epoch_);
      log.seconds += r.seconds;
      log.frames += config_.frames_per_step * scenes_.size();
      log.compute_seconds += r.compute_seconds;
      log.staging_seconds += r.staging_seconds;
      log.reduce_seconds += r.reduce_seconds;
      if (on_step) on_step(r);
    } while (steps_done_ % steps_per_epoch_ != 0);
    history_.push_back(log);
    if (!checkpoint.empty() && comm_->isRoot()) saveCheckpoint(checkpoint);  // one writer per job
    if (on_epoch) on_epoch(log);
  }
}

}  // namespace lightloc::train
