// The regression head's training loop over the descriptor cache, with RSD.
#include "lightloc/train/scr_trainer.h"

#include "base/error.h"
#include "ops/concat.h"
#include "ops/gather.h"
#include "ops/l2norm.h"
#include "ops/nn/module.h"
#include "ops/noise.h"
#include "ops/philox.h"
#include "ops/segment_median.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>

namespace lightloc::train {

namespace {

// The noise draws of the class channels get their own Philox stream.
constexpr uint32_t kNoiseStream = 7;

}  // namespace

ScrTrainer::ScrTrainer(rt::Context& context, model::LightLocModel& model, const TrainingFeatures& features,
                       std::vector<int32_t> frame_labels, const ScrConfig& config, const ScrParallel& parallel)
    : context_(context),
      model_(model),
      features_(features),
      config_(config),
      deterministic_reduce_(parallel.deterministic_reduce),
      unit_frames_(parallel.unit_frames) {
  if (unit_frames_ == 0) throw InputError("SCR: unit_frames must be positive");
  if (parallel.comm) {
    comm_ = parallel.comm;
  } else {
    own_comm_ = parallel::makeLocalCommunicator();
    comm_ = own_comm_.get();
  }
  if (config.epochs == 0 || config.frames_per_step == 0 || config.voxels_per_frame == 0) {
    throw InputError("SCR: epochs, frames_per_step and voxels_per_frame must be positive");
  }
  if (features.cached.empty()) throw InputError("SCR: the descriptor cache is empty (no training voxel)");
  const uint64_t frames = features.frame_cached.size();
  nominal_steps_ = (frames + config.frames_per_step - 1) / config.frames_per_step;
  RsdConfig rsd = config.rsd;
  rsd.epochs = config.epochs;
  rsd_ =
      std::make_unique<RsdSampler>(rsd, std::vector<int>(frame_labels.begin(), frame_labels.end()), config.seed + 8191);
  ScrStepConfig step;
  step.max_grad_norm = config.max_grad_norm;
  step.adamw = config.adamw;
  step.schedule.max_lr = config.max_lr;
  step.schedule.total_steps = nominal_steps_ * config.epochs;
  step_ = std::make_unique<ScrTrainStep>(context, model.regressor(), step);
  noise_key_ = ops::makePhiloxKey(context, "scr.noise_key", static_cast<uint32_t>(config.seed + 24601), 0);
}

ScrTrainer::~ScrTrainer() = default;

uint64_t ScrTrainer::estimatedSteps(uint32_t first_epoch) const {
  const double frames = static_cast<double>(features_.frame_cached.size());
  const double keep = rsd_->schedule().keep_ratio;
  uint64_t steps = 0;
  for (uint32_t e = first_epoch; e < config_.epochs; ++e) {
    const int stage = static_cast<int>(rsd_->stageOf(e));
    const double n = std::floor(frames * std::pow(keep, stage));
    steps += static_cast<uint64_t>(std::ceil(n / config_.frames_per_step));
  }
  return steps;
}

void ScrTrainer::computeClassFeatures() {
  const RowStore& pooled = *features_.pooled;
  const uint64_t k = model_.classes();
  class_features_ = ops::Tensor(context_, "scr.class_features", pooled.rows(), k);
  if (!model_.config().class_guidance) return;  // zero class channels: tensors start zeroed
  rt::Stream stream(context_);
  for (size_t c = 0; c < pooled.chunks(); ++c) {
    const uint64_t first = c * pooled.rowsPerChunk();
    const uint64_t used = std::min(pooled.rowsPerChunk(), pooled.rows() - first);
    const ops::Tensor rows = pooled.chunk(c).rowSlice(0, used);
    const ops::Tensor& logits = model_.classifier().forward(stream, rows, {false, nullptr});
    ops::Tensor normalized = class_features_.rowSlice(first, used);
    ops::l2NormalizeForward(stream, logits, normalized);
    stream.submitAndWait();  // the classifier's output is reused by the next chunk
  }
}

ScrTrainer::Batch ScrTrainer::drawBatch(uint64_t step, const std::vector<uint32_t>& frames,
                                        std::mt19937_64& rng) const {
  Batch batch;
  // This step's frames, one cached pass each, ordered by descriptor chunk for the gathers.
  for (uint64_t i = step * config_.frames_per_step;
       i < std::min<uint64_t>(frames.size(), (step + 1) * config_.frames_per_step); ++i) {
    const std::vector<uint32_t>& options = features_.frame_cached.at(frames[i]);
    if (options.empty()) continue;
    batch.entries.push_back(
        &features_.cached[options[std::uniform_int_distribution<size_t>(0, options.size() - 1)(rng)]]);
  }
  std::stable_sort(batch.entries.begin(), batch.entries.end(), [&](const CachedFrame* a, const CachedFrame* b) {
    return features_.descriptors->chunkOf(a->first_row) < features_.descriptors->chunkOf(b->first_row);
  });
  const uint32_t v = config_.voxels_per_frame;
  for (const CachedFrame* e : batch.entries) {
    std::vector<uint32_t> local(e->rows);
    std::iota(local.begin(), local.end(), 0u);
    if (e->rows >= v) {
      // Without replacement: a partial shuffle of the frame's cached voxels.
      for (uint32_t i = 0; i < v; ++i)
        std::swap(local[i], local[std::uniform_int_distribution<uint32_t>(i, e->rows - 1)(rng)]);
      local.resize(v);
    } else {
      // Fewer cached voxels than samples: draw with replacement so every frame weighs the same.
      std::vector<uint32_t> drawn(v);
      for (uint32_t& d : drawn) d = std::uniform_int_distribution<uint32_t>(0, e->rows - 1)(rng);
      local = std::move(drawn);
    }
    for (uint32_t l : local) {
      batch.rows.push_back(e->first_row + l);
      batch.row_class.push_back(static_cast<int32_t>(e->pooled_row));
    }
    batch.offsets.push_back(static_cast<int32_t>(batch.rows.size()));
  }
  return batch;
}

void ScrTrainer::recordEntries(rt::Stream& stream, const Batch& batch, size_t first, size_t end, float gradient_scale) {
  const uint64_t k = model_.classes(), c = features_.descriptors->cols();
  const uint64_t row0 = static_cast<uint64_t>(batch.offsets[first]),
                 row_end = static_cast<uint64_t>(batch.offsets[end]);
  const uint64_t n = row_end - row0;
  ops::ensureShape(context_, desc_, "scr.batch_descriptors", n, c);
  ops::ensureShape(context_, target_, "scr.batch_targets", n, 3);
  ops::ensureShape(context_, row_class_, "scr.batch_class", n, k);
  ops::ensureShape(context_, input_, "scr.batch_input", n, k + c);
  const std::vector<uint64_t> rows(batch.rows.begin() + long(row0), batch.rows.begin() + long(row_end));
  const std::vector<int32_t> row_class(batch.row_class.begin() + long(row0), batch.row_class.begin() + long(row_end));
  const RowGather plan = features_.descriptors->plan(rows);
  features_.descriptors->gather(stream, plan, desc_);
  features_.targets->gather(stream, plan, target_);
  const ops::GatherIndex class_index =
      ops::GatherIndex::build(context_, "scr.row_class", row_class, class_features_.rows());
  model::regressorInput(stream, class_features_, class_index, desc_, row_class_, input_);
  ops::setPhiloxKey(noise_key_, static_cast<uint32_t>(config_.seed + 24601), static_cast<uint32_t>(step_->stepsDone()));
  ops::NoiseOptions noise;
  noise.sigma = config_.noise_sigma;
  noise.noisy_cols = k;
  noise.random = {&noise_key_, kNoiseStream};
  noise.first_row = row0;  // the draws of these rows in the whole batch, on whichever rank
  ops::addGaussianNoise(stream, input_, input_, noise);
  step_->recordGradients(stream, input_, target_, gradient_scale);
}

void ScrTrainer::recordMedians(rt::Stream& stream, const Batch& batch, size_t first, size_t end) {
  std::vector<int32_t> offsets;
  for (size_t i = first; i <= end; ++i) offsets.push_back(batch.offsets[i] - batch.offsets[first]);
  offsets_ = ops::Tensor(context_, "scr.frame_offsets", 1, offsets.size(), ops::DType::I32);
  offsets_.uploadInts(offsets);
  ops::ensureShape(context_, medians_, "scr.frame_medians", 1, end - first);
  ops::segmentMedian(stream, step_->rowLoss(), offsets_, medians_);
}

ScrEpoch ScrTrainer::runEpoch(uint32_t epoch, const std::function<void(uint64_t, uint64_t, double)>& step_done) {
  if (!class_features_.defined()) throw Error("SCR: computeClassFeatures() must run before the first epoch");
  const auto start = std::chrono::steady_clock::now();
  ScrEpoch result;
  result.epoch = epoch;
  std::vector<uint32_t> frames = rsd_->beginEpoch(epoch);
  result.rsd_message = rsd_->lastMessage();
  const bool recording = rsd_->recording(epoch);
  std::mt19937_64 rng(config_.seed * 1000003ULL + epoch);
  const uint64_t steps = (frames.size() + config_.frames_per_step - 1) / config_.frames_per_step;
  const bool alone = comm_->size() == 1 && !deterministic_reduce_;
  rt::Stream stream(context_);
  double loss_sum = 0.0;
  for (uint64_t s = 0; s < steps; ++s) {
    const Batch batch = drawBatch(s, frames, rng);
    if (batch.entries.empty()) continue;
    const size_t entries = batch.entries.size();
    const uint64_t n = batch.rows.size();
    // RSD's epochs are shorter than the nominal one: map them onto the nominal schedule.
    const uint64_t position = epoch * nominal_steps_ + s * nominal_steps_ / std::max<uint64_t>(1, steps);
    const double lr = step_->setLearningRate(position);
    std::vector<float> medians;
    ScrStepResult r;
    if (alone) {
      recordEntries(stream, batch, 0, entries, 1.0f);
      step_->recordUpdate(stream);
      if (recording) recordMedians(stream, batch, 0, entries);
      stream.submitAndWait();
      r = step_->collect(lr);
      if (recording) medians = medians_.download();
    } else {
      r = sharedStep(stream, batch, lr, recording, medians, result);
    }
    if (recording) {
      for (size_t i = 0; i < entries; ++i) rsd_->record(epoch, batch.entries[i]->frame, medians[i]);
    }
    loss_sum += r.loss * static_cast<double>(n);
    result.rows += n;
    result.frames += entries;
    result.lr_end = lr;
    ++result.steps;
    if (step_done) step_done(s + 1, steps, r.loss * model_.config().coordinate_scale);
  }
  // The head trains on targets divided by the coordinate scale; report metres.
  result.loss = result.rows ? loss_sum / static_cast<double>(result.rows) * model_.config().coordinate_scale : 0.0;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightloc::train
