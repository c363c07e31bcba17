// A bounded read-ahead of training frames: a worker thread loads the next frames of a known order
// while the device trains on the current ones, holding at most `capacity` loaded frames, so the
// memory of pre-training is bounded by that number and one batch (not by the dataset: a 350 k
// frame scene list costs the same). Frames come out in the order the job source gives them.
#pragma once

#include "lightloc/data/point_cloud.h"

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>

namespace lightloc::train {

// One frame to load: the caller's key for it (its place in the order) and where it is.
struct FrameJob {
  uint64_t key = 0;
  size_t scene = 0, sequence = 0, frame = 0;
};

class FramePrefetcher {
 public:
  // The next job in order, or nullopt when there are no more (called on the worker thread).
  using NextJob = std::function<std::optional<FrameJob>()>;
  // Loads a job's points (called on the worker thread; must not touch state the caller changes).
  using Load = std::function<data::PointCloud(const FrameJob&)>;

  // Starts the worker; capacity >= 1 loaded frames are held at most.
  FramePrefetcher(size_t capacity, NextJob next, Load load);
  // Stops the worker (a load in progress finishes first) and drops what it holds.
  ~FramePrefetcher();
  FramePrefetcher(const FramePrefetcher&) = delete;
  FramePrefetcher& operator=(const FramePrefetcher&) = delete;

  // The next job and its points, waiting for the worker; nullopt after the last job. A load's
  // exception is rethrown here, in order (the frames before it come out first).
  std::optional<std::pair<FrameJob, data::PointCloud>> take();
  size_t capacity() const { return capacity_; }
  // The most loaded frames held at once so far (<= capacity).
  size_t peakHeld() const;

 private:
  struct Item {
    FrameJob job;
    data::PointCloud cloud;
    std::exception_ptr error;
  };
  void work();

  const size_t capacity_;
  NextJob next_;
  Load load_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Item> queue_;
  bool stop_ = false, finished_ = false;
  size_t peak_ = 0;
  std::thread worker_;
};

}  // namespace lightloc::train
