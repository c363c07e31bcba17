// An SCR step split over the ranks of a job: each rank trains its block of the step's frame units,
// the gradients, the loss and the RSD medians are summed over ranks, every rank updates alike.
#include "lightloc/train/scr_trainer.h"

#include "lightloc/parallel/ordered_sum.h"
#include "lightloc/parallel/work_share.h"

#include <algorithm>
#include <chrono>

namespace lightloc::train {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

ScrStepResult ScrTrainer::sharedStep(rt::Stream& stream, const Batch& batch, double lr, bool recording,
                                     std::vector<float>& medians, ScrEpoch& epoch) {
  const size_t entries = batch.entries.size();
  const uint64_t units = (entries + unit_frames_ - 1) / unit_frames_;
  const parallel::Share share = parallel::shareOf(units, comm_->rank(), comm_->size());
  const size_t first = std::min<size_t>(entries, share.begin * unit_frames_);
  const size_t end = std::min<size_t>(entries, share.end * unit_frames_);
  const double all_rows = static_cast<double>(batch.rows.size());
  const ops::Tensor& grads = step_->arena().grads();
  const size_t params = grads.rows() * grads.cols();
  // Gradients, the loss slot, and (default reduction, recording epochs) one median per entry.
  std::vector<float> flat(params + 1 + (recording && !deterministic_reduce_ ? entries : 0), 0.0f);
  medians.assign(recording ? entries : 0, 0.0f);
  auto rowsOf = [&](size_t a, size_t b) { return double(batch.offsets[b] - batch.offsets[a]); };

  if (!deterministic_reduce_) {
    if (first < end) {
      const float share_of_rows = static_cast<float>(rowsOf(first, end) / all_rows);
      recordEntries(stream, batch, first, end, share_of_rows);
      if (recording) recordMedians(stream, batch, first, end);
      stream.submitAndWait();
      auto t = Clock::now();
      const std::vector<float> g = grads.download();
      std::copy(g.begin(), g.end(), flat.begin());
      flat[params] = step_->meanLoss().download()[0] * share_of_rows;
      if (recording) {
        const std::vector<float> m = medians_.download();
        std::copy(m.begin(), m.end(), flat.begin() + long(params + 1 + first));
      }
      epoch.staging_seconds += since(t);
    }
    const auto t = Clock::now();
    comm_->allreduceSum(std::span<float>(flat));  // medians: one rank's value plus zeros, exact
    epoch.reduce_seconds += since(t);
    if (recording) std::copy(flat.begin() + long(params + 1), flat.end(), medians.begin());
  } else {
    parallel::OrderedSum sum(params + 1);
    std::vector<float> weights, contribution(params + 1);
    for (uint64_t u = share.begin; u < share.end; ++u) {
      const size_t a = u * unit_frames_, b = std::min<size_t>(entries, a + unit_frames_);
      recordEntries(stream, batch, a, b, 1.0f);
      if (recording) recordMedians(stream, batch, a, b);
      stream.submitAndWait();
      const auto t = Clock::now();
      const std::vector<float> g = grads.download();
      std::copy(g.begin(), g.end(), contribution.begin());
      contribution[params] = step_->meanLoss().download()[0];
      sum.add(contribution);
      if (recording) {
        const std::vector<float> m = medians_.download();
        std::copy(m.begin(), m.end(), medians.begin() + long(a));
      }
      weights.push_back(static_cast<float>(rowsOf(a, b) / all_rows));
      epoch.staging_seconds += since(t);
    }
    const auto t = Clock::now();
    flat = sum.finish(*comm_, weights);
    if (recording) comm_->allreduceSum(std::span<float>(medians));
    epoch.reduce_seconds += since(t);
  }
  auto t = Clock::now();
  ops::Tensor summed = grads;
  summed.upload(std::span<const float>(flat).first(params));
  epoch.staging_seconds += since(t);
  step_->recordUpdate(stream);
  stream.submitAndWait();
  return step_->collect(lr, flat[params]);
}

}  // namespace lightloc::train
