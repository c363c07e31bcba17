// Small helpers shared by the benchmarks: timing, table printing.
#pragma once

#include <chrono>
#include <functional>
#include <string>

namespace lightloc::bench {

// Seconds of wall time per call of `fn`, repeated until at least `min_seconds` have passed
// (after one untimed warm-up call); returns the median of the repetitions.
double timeMedian(const std::function<void()>& fn, double min_seconds = 1.0, int min_reps = 3);

// Current wall time in seconds.
inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace lightloc::bench
