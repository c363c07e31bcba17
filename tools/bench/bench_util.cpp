// Timing helpers for the benchmarks.
#include "tools/bench/bench_util.h"

#include "base/error.h"
#include "runtime/lavapipe_width.h"

#include <algorithm>
#include <cstdio>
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

std::vector<rt::KernelFamily> benchFamilies(const std::string& which) {
  if (which == "both") return {rt::KernelFamily::Subgroup, rt::KernelFamily::Tiled};
  if (which == "subgroup" || which == "cpu") return {rt::KernelFamily::Subgroup};
  if (which == "tiled" || which == "gpu") return {rt::KernelFamily::Tiled};
  throw InputError("--kernels '" + which + "': expected both, subgroup (cpu) or tiled (gpu)");
}

std::string deviceSummary(const rt::Context& ctx) {
  std::string s = ctx.description().name + " (subgroup " + std::to_string(ctx.limits().subgroup_size);
  if (ctx.isLavapipe()) s += ", lavapipe vector width " + rt::describeLavapipeWidth();
  return s + ")";
}

std::string cell(double value, const char* format) {
  if (!(value > 0)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), format, value);
  return buf;
}

}  // namespace lightloc::bench
