// A pre-training step: this rank's share of the step's (scene, frame slot) units, the gradient
// exchange between ranks, the update; and the frame read-ahead that feeds it.
#include "lightloc/train/backbone_trainer.h"

#include "base/error.h"
#include "lightloc/parallel/ordered_sum.h"
#include "lightloc/parallel/work_share.h"

#include <algorithm>
#include <chrono>
#include <memory>

namespace lightloc::train {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

void BackboneTrainer::startPrefetch(uint64_t global_step, uint64_t unit) {
  prefetch_.reset();  // joins the old worker before the new one reads the same scenes
  const uint64_t per_step = scenes_.size() * config_.frames_per_step, total = totalSteps();
  const parallel::Share share = parallel::shareOf(per_step, comm_->rank(), comm_->size());
  // Worker-side state: the position in this rank's order and each scene's current epoch order.
  struct Cursor {
    uint64_t step, unit;
    std::vector<std::pair<uint64_t, std::vector<size_t>>> orders;  // per scene: (epoch, order)
  };
  auto cursor = std::make_shared<Cursor>(Cursor{global_step, unit, {}});
  cursor->orders.assign(scenes_.size(), {~uint64_t{0}, {}});
  auto next = [this, cursor, share, per_step, total]() -> std::optional<FrameJob> {
    if (cursor->step >= total || share.size() == 0) return std::nullopt;
    const size_t scene = cursor->unit / config_.frames_per_step;
    const uint64_t slot = cursor->unit % config_.frames_per_step, epoch = cursor->step / steps_per_epoch_;
    auto& [order_epoch, order] = cursor->orders[scene];
    if (order_epoch != epoch) {
      order = epochOrder(scene, epoch);
      order_epoch = epoch;
    }
    const uint64_t k = cursor->step % steps_per_epoch_;
    const auto [sequence, frame] = frame_index_[scene][order[(k * config_.frames_per_step + slot) % order.size()]];
    FrameJob job{cursor->step * per_step + cursor->unit, scene, sequence, frame};
    if (++cursor->unit >= share.end) {
      ++cursor->step;
      cursor->unit = share.begin;
    }
    return job;
  };
  auto load = [this](const FrameJob& job) { return scenes_[job.scene].sequences[job.sequence].loadPoints(job.frame); };
  prefetch_ = std::make_unique<FramePrefetcher>(parallel_.prefetch_frames, next, load);
  prefetch_next_key_ = global_step * per_step + unit;
}

std::pair<std::pair<size_t, size_t>, data::PointCloud> BackboneTrainer::takeFrame(size_t scene, uint64_t global_step,
                                                                                  uint32_t slot) {
  const uint64_t per_step = scenes_.size() * config_.frames_per_step;
  const uint64_t unit = scene * config_.frames_per_step + slot, key = global_step * per_step + unit;
  const parallel::Share share = parallel::shareOf(per_step, comm_->rank(), comm_->size());
  if (!share.contains(unit)) {
    // Outside this rank's order (a direct accumulateScene call in a job of several ranks): no read-ahead.
    const auto frames = drawFrames(scene, global_step);
    const auto where = frame_index_[scene][frames[slot]];
    return {where, scenes_[scene].sequences[where.first].loadPoints(where.second)};
  }
  if (!prefetch_ || key != prefetch_next_key_) startPrefetch(global_step, unit);
  std::optional<std::pair<FrameJob, data::PointCloud>> item = prefetch_->take();
  if (!item || item->first.key != key) throw Error("backbone trainer: the frame read-ahead is out of order");
  peak_prefetched_ = std::max(peak_prefetched_, prefetch_->peakHeld());
  prefetch_next_key_ = unit + 1 < share.end ? key + 1 : (global_step + 1) * per_step + share.begin;
  // The first element named: from a braced list std::pair would take its const& constructor and copy the points.
  return {std::pair<size_t, size_t>{item->first.sequence, item->first.frame}, std::move(item->second)};
}

void BackboneTrainer::localStep(BackboneStepReport& r) {
  const auto start = Clock::now();
  for (size_t s = 0; s < scenes_.size(); ++s) r.scene_losses.push_back(accumulateScene(s, steps_done_, s > 0));
  r.local_frames = uint64_t(config_.frames_per_step) * scenes_.size();
  r.compute_seconds = since(start);
}

void BackboneTrainer::sharedStep(BackboneStepReport& r) {
  const uint64_t step = steps_done_, per_scene = config_.frames_per_step;
  const size_t scenes = scenes_.size(), params = staging_->elements();
  const parallel::Share share = parallel::shareOf(scenes * per_scene, comm_->rank(), comm_->size());
  r.local_frames = share.size();
  // The exchanged vector: every gradient, then one loss slot per scene (the scene's mean loss,
  // as this rank's rows' share of it), so losses travel in the same collective.
  std::vector<float> flat(params + scenes, 0.0f);
  auto keepFor = [&](std::vector<bool>& keep, size_t scene) {
    std::fill(keep.begin(), keep.begin() + long(head_tensor_begin_[0]), true);  // the encoder
    std::fill(keep.begin() + long(head_tensor_begin_[scene]), keep.begin() + long(head_tensor_begin_[scene + 1]), true);
  };
  std::vector<bool> keep(staging_->tensors(), false);

  if (!parallel_.deterministic_reduce) {
    bool any = false;
    for (size_t s = 0; s < scenes; ++s) {
      const uint64_t lo = std::max<uint64_t>(share.begin, s * per_scene);
      const uint64_t hi = std::min<uint64_t>(share.end, (s + 1) * per_scene);
      double factor = 0.0;
      // Every rank joins every scene's count exchange, with 0 rows where it has none of its frames.
      auto exchange = [&](uint64_t rows) {
        const auto t = Clock::now();
        int64_t all = static_cast<int64_t>(rows);
        comm_->allreduceSum(std::span<int64_t>(&all, 1));
        r.reduce_seconds += since(t);
        factor = all > 0 ? double(rows) / double(all) : 0.0;
        return factor;
      };
      if (lo >= hi) {
        exchange(0);
        continue;
      }
      const auto t = Clock::now();
      const double reduce_before = r.reduce_seconds;
      const double loss =
          runBatch(s, step, uint32_t(lo - s * per_scene), uint32_t(hi - s * per_scene), any, exchange).first;
      r.compute_seconds += since(t) - (r.reduce_seconds - reduce_before);
      flat[params + s] = static_cast<float>(loss * factor);
      keepFor(keep, s);
      any = true;
    }
    auto t = Clock::now();
    staging_->download(flat, &keep);  // ranks with no frame of a scene send zeros for its head
    r.staging_seconds += since(t);
    t = Clock::now();
    comm_->allreduceSum(std::span<float>(flat));
    r.reduce_seconds += since(t);
  } else {
    parallel::OrderedSum sum(flat.size());
    std::vector<int64_t> rows_per_scene(scenes, 0);
    std::vector<std::pair<size_t, uint64_t>> unit_rows;  // (scene, rows) per unit
    for (uint64_t u = share.begin; u < share.end; ++u) {
      const size_t s = u / per_scene;
      const uint32_t slot = uint32_t(u % per_scene);
      auto t = Clock::now();
      const auto [loss, rows] = runBatch(s, step, slot, slot + 1, false, {});
      r.compute_seconds += since(t);
      t = Clock::now();
      std::fill(keep.begin(), keep.end(), false);
      keepFor(keep, s);
      staging_->download(flat, &keep);
      std::fill(flat.begin() + long(params), flat.end(), 0.0f);
      flat[params + s] = static_cast<float>(loss);
      sum.add(flat);
      r.staging_seconds += since(t);
      rows_per_scene[s] += static_cast<int64_t>(rows);
      unit_rows.emplace_back(s, rows);
    }
    const auto t = Clock::now();
    comm_->allreduceSum(std::span<int64_t>(rows_per_scene));  // integers: exact in any order
    std::vector<float> weights;
    weights.reserve(unit_rows.size());
    for (const auto& [s, rows] : unit_rows) {
      weights.push_back(rows_per_scene[s] > 0 ? static_cast<float>(double(rows) / double(rows_per_scene[s])) : 0.0f);
    }
    flat = sum.finish(*comm_, weights);
    r.reduce_seconds += since(t);
  }
  const auto t = Clock::now();
  staging_->upload(flat);
  r.staging_seconds += since(t);
  for (size_t s = 0; s < scenes; ++s) r.scene_losses.push_back(flat[params + s]);
}

BackboneStepReport BackboneTrainer::step() {
  if (steps_done_ >= totalSteps()) throw Error("backbone trainer: all " + std::to_string(totalSteps()) + " steps done");
  const auto start = Clock::now();
  BackboneStepReport r;
  r.global_step = steps_done_;
  r.epoch = epochsDone();
  r.step_in_epoch = steps_done_ % steps_per_epoch_;
  r.steps_per_epoch = steps_per_epoch_;
  r.total_steps = totalSteps();
  r.lr = ops::oneCycleLr({config_.max_lr, totalSteps()}, steps_done_);
  if (comm_->size() == 1 && !parallel_.deterministic_reduce) {
    localStep(r);
  } else {
    sharedStep(r);
  }
  r.grad_norm = applyUpdate(steps_done_);
  ++steps_done_;
  r.seconds = since(start);
  r.frames_per_second = double(config_.frames_per_step * scenes_.size()) / std::max(r.seconds, 1e-9);
  return r;
}

}  // namespace lightloc::train
