// A sum over ranks that is bit-identical for any number of ranks: every work unit's contribution
// is kept, then folded in the global unit order, ((0 + w0 g0) + w1 g1) + ..., along a chain
// rank 0 -> 1 -> ... -> N-1 (each rank continues the running sum with its own block, as one
// process would), and the last rank broadcasts the result. The price of reproducibility: a rank
// holds its units' contributions until the fold (units x elements floats) and the chain is serial
// (N - 1 transfers and a broadcast instead of one allreduce). Used by --deterministic-reduce.
#pragma once

#include "lightloc/parallel/communicator.h"

#include <span>
#include <vector>

namespace lightloc::parallel {

class OrderedSum {
 public:
  // Sums vectors of `elements` floats.
  explicit OrderedSum(size_t elements) : elements_(elements) {}

  // Keeps the contribution of this rank's next unit (units are added in global order).
  void add(std::span<const float> contribution);
  // Units added so far.
  size_t units() const { return units_.size(); }
  // The fold over every rank's units with this rank's units weighted by `weights` (one per unit
  // added here): the same vector on every rank. Clears the units. Error for a size mismatch.
  std::vector<float> finish(Communicator& comm, std::span<const float> weights);

 private:
  size_t elements_;
  std::vector<std::vector<float>> units_;
};

}  // namespace lightloc::parallel
