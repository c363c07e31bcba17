// The gradient exchange of data-parallel training (lightloc-bench exchange, run under mpirun -np N):
// per step, the host staging of the full model's gradients (download + upload on this rank's
// device), one MPI_Allreduce of them, and the fixed-order chain of --deterministic-reduce, beside a
// memcpy of the same bytes (the host memory bandwidth the exchange is bounded by on one host).
#pragma once

#include <cstdint>

namespace lightloc::bench {

struct ExchangeBenchOptions {
  bool half_width = false;  // the demo encoder's widths instead of the released ones
  uint32_t heads = 1;       // pre-training scenes (one regression head each)
  uint32_t rounds = 5;      // timed rounds after a warm-up
};

// Runs it and prints the figures (rank 0); returns 0.
int runExchangeBench(const ExchangeBenchOptions& options);

}  // namespace lightloc::bench
