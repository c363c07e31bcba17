// The GEMM benchmark (lightloc-bench gemm).
#pragma once

#include <string>

namespace lightloc::bench {

struct GemmBenchOptions {
  double min_seconds = 1.0;      // timing budget per shape and implementation
  bool quick = false;            // only the 16384x512x512 reference shapes
  bool sweep = false;            // instead: interleaved rounds over tile configurations (tuning), per family
  std::string kernels = "both";  // kernel families timed side by side: both, subgroup, tiled
};

// Runs the benchmark, prints the table; returns 1 when a device result is wrong.
int runGemmBench(const GemmBenchOptions& options);

}  // namespace lightloc::bench
