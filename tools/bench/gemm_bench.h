// The GEMM benchmark (lightloc-bench gemm).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::bench {

struct GemmBenchOptions {
  double min_seconds = 1.0;      // timing budget per shape and implementation
  bool quick = false;            // only the 16384x512x512 reference shapes
  bool sweep = false;            // instead: interleaved rounds over tile configurations (tuning), per family
  std::string kernels = "both";  // kernel families timed side by side: both, subgroup, tiled
  // The subgroup sweep's shape: NN/NT multiply M x K by K x N; TN forms the K x N weight gradient over M rows.
  std::vector<uint64_t> sweep_shape = {16384, 512, 512};
};

// Runs the benchmark, prints the table; returns 1 when a device result is wrong.
int runGemmBench(const GemmBenchOptions& options);

}  // namespace lightloc::bench
