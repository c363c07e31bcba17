// The read-ahead worker of FramePrefetcher.
#include "lightloc/train/frame_prefetch.h"

#include "base/error.h"

#include <algorithm>

namespace lightloc::train {

FramePrefetcher::FramePrefetcher(size_t capacity, NextJob next, Load load)
    : capacity_(capacity), next_(std::move(next)), load_(std::move(load)) {
  if (capacity_ == 0) throw InputError("frame prefetch: the queue must hold at least one frame");
  worker_ = std::thread([this] { work(); });
}

FramePrefetcher::~FramePrefetcher() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  worker_.join();
}

void FramePrefetcher::work() {
  for (;;) {
    {
      // A slot is reserved before loading: the frame being loaded counts against the capacity.
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return stop_ || queue_.size() < capacity_; });
      if (stop_) return;
    }
    Item item;
    bool last = false;
    try {
      const std::optional<FrameJob> job = next_();
      if (!job) {
        last = true;
      } else {
        item.job = *job;
        item.cloud = load_(*job);
      }
    } catch (...) {
      item.error = std::current_exception();
      last = true;
    }
    {
      std::lock_guard lock(mutex_);
      if (item.error || !last) {
        queue_.push_back(std::move(item));
        peak_ = std::max(peak_, queue_.size());
      }
      finished_ = last;
    }
    changed_.notify_all();
    if (last) return;
  }
}

std::optional<std::pair<FrameJob, data::PointCloud>> FramePrefetcher::take() {
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return !queue_.empty() || finished_; });
  if (queue_.empty()) return std::nullopt;
  Item item = std::move(queue_.front());
  queue_.pop_front();
  lock.unlock();
  changed_.notify_all();
  if (item.error) std::rethrow_exception(item.error);
  return std::pair{item.job, std::move(item.cloud)};
}

size_t FramePrefetcher::peakHeld() const {
  std::lock_guard lock(mutex_);
  return peak_;
}

}  // namespace lightloc::train
