// Timing helpers for the benchmarks.
#include "tools/bench/bench_util.h"

#include <algorithm>
#include <vector>

namespace lightloc::bench {

double timeMedian(const std::function<void()>& fn, double min_seconds, int min_reps) {
  fn();  // warm-up: pipeline creation, first-touch page faults
  std::vector<double> samples;
  const double start = now();
  while (static_cast<int>(samples.size()) < min_reps || now() - start < min_seconds) {
    const double t0 = now();
    fn();
    samples.push_back(now() - t0);
    if (samples.size() >= 50) break;
  }
  std::sort(samples.begin(), samples.end());
  return samples[samples.size() / 2];
}

}  // namespace lightloc::bench
