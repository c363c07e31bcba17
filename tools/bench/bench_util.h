// Small helpers shared by the benchmarks: timing, table printing.
#pragma once

#include "runtime/context.h"
#include "runtime/kernel_profile.h"

#include <chrono>
#include <functional>
#include <string>
#include <vector>

namespace lightloc::bench {

// Seconds of wall time per call of `fn`, repeated until at least `min_seconds` have passed
// (after one untimed warm-up call); returns the median of the repetitions.
double timeMedian(const std::function<void()>& fn, double min_seconds = 1.0, int min_reps = 3);

// Current wall time in seconds.
inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The kernel families a benchmark runs for --kernels: "both" (subgroup, then tiled), "subgroup"
// (or "cpu"), "tiled" (or "gpu"); throws InputError otherwise.
std::vector<rt::KernelFamily> benchFamilies(const std::string& which);

// The device line of every benchmark header: the device's name, its subgroup size and, on
// lavapipe, the vector width in force and why (runtime/lavapipe_width.h).
std::string deviceSummary(const rt::Context& ctx);

// `value` printed with `format`, or "-" when it is not positive (a family that did not run).
std::string cell(double value, const char* format);

}  // namespace lightloc::bench
