// The frame read-ahead: frames come out in order, the worker never holds more than its capacity
// however long the list (100,000 jobs through a queue of 3), a load error comes out in its place,
// and stopping mid-list joins cleanly.
#include "lightloc/train/frame_prefetch.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace lightloc::train {
namespace {

// Jobs 0 .. count-1 with frame = key.
FramePrefetcher::NextJob countingJobs(uint64_t count) {
  auto next = std::make_shared<uint64_t>(0);
  return [next, count]() -> std::optional<FrameJob> {
    if (*next >= count) return std::nullopt;
    const uint64_t key = (*next)++;
    return FrameJob{key, 0, 0, static_cast<size_t>(key)};
  };
}

// A cloud of (key % 7) + 1 points whose intensity is the key.
data::PointCloud cloudOf(const FrameJob& job) {
  data::PointCloud cloud;
  for (size_t i = 0; i <= job.key % 7; ++i) data::addPoint(cloud, 1.0f, 2.0f, 3.0f, float(job.key));
  return cloud;
}

TEST(FramePrefetchTest, ALongListGoesThroughInOrderWithinTheCapacity) {
  const uint64_t jobs = 100000;
  std::atomic<size_t> loaded{0}, taken{0}, most_ahead{0};
  FramePrefetcher prefetch(3, countingJobs(jobs), [&](const FrameJob& job) {
    // Loaded but not yet taken: what the worker holds (the frame being loaded included).
    const size_t ahead = ++loaded - taken.load();
    size_t seen = most_ahead.load();
    while (ahead > seen && !most_ahead.compare_exchange_weak(seen, ahead)) {
    }
    return cloudOf(job);
  });
  for (uint64_t k = 0; k < jobs; ++k) {
    auto item = prefetch.take();
    ASSERT_TRUE(item.has_value()) << "job " << k;
    ++taken;
    ASSERT_EQ(item->first.key, k);
    ASSERT_EQ(item->second.points.size(), k % 7 + 1);
    ASSERT_EQ(item->second.points[0][3], float(k));
    if (k % 20000 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));  // the worker fills up
  }
  EXPECT_FALSE(prefetch.take().has_value()) << "after the last job";
  EXPECT_FALSE(prefetch.take().has_value()) << "and again";
  EXPECT_EQ(prefetch.peakHeld(), 3u) << "a slow consumer lets the queue fill, never beyond";
  EXPECT_LE(most_ahead.load(), 4u) << "loaded and untaken: the queue plus the frame the consumer is taking";
}

TEST(FramePrefetchTest, ALoadErrorComesOutInItsPlace) {
  FramePrefetcher prefetch(4, countingJobs(10), [](const FrameJob& job) {
    if (job.key == 5) throw InputError("scan 5: truncated");
    return cloudOf(job);
  });
  for (uint64_t k = 0; k < 5; ++k) ASSERT_EQ(prefetch.take()->first.key, k);
  try {
    prefetch.take();
    FAIL() << "the error of job 5";
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "scan 5: truncated");
  }
  EXPECT_FALSE(prefetch.take().has_value()) << "nothing after the error";
}

TEST(FramePrefetchTest, StopsMidListAndRefusesAZeroCapacity) {
  {
    FramePrefetcher prefetch(2, countingJobs(1000000), cloudOf);
    EXPECT_EQ(prefetch.take()->first.key, 0u);
  }  // the destructor joins a worker that waits for room
  EXPECT_THROW(FramePrefetcher(0, countingJobs(1), cloudOf), InputError);
}

}  // namespace
}  // namespace lightloc::train
