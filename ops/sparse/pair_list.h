// The pair list of a kernel map: for each kernel offset k, the pairs (input row, output row) that
// exist, in increasing output row, one offset after the other. The weight gradient of a sparse
// convolution runs over it (shaders/sparse_conv_wgrad.comp), so that the many rows without a
// neighbour at an offset cost nothing. Built on the device by a prefix sum: deterministic.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::ops::sparse {

struct PairList {
  // 1 x 2 (rows x volume) int32: entry 2 p is pair p's input row, 2 p + 1 its output row; only
  // the first offsets[volume] pairs are written.
  Tensor pairs;
  // 1 x (volume + 1) int32: pairs of offset k are [offsets[k], offsets[k + 1]).
  Tensor offsets;
  uint32_t volume = 0;
  bool defined() const { return offsets.defined(); }
};

// Records the pair list of `nbr` (rows x volume int32, -1 where absent). Returns an undefined list
// where it would exceed one storage binding (the caller keeps the table's own order); an empty
// table gives a list of empty offsets.
PairList recordPairList(rt::Stream& stream, const Tensor& nbr, const std::string& name);

// The pair list of `nbr` on the host: the reference the device build is tested against.
std::vector<int32_t> referencePairList(const std::vector<int32_t>& nbr, uint64_t rows, uint32_t volume,
                                       std::vector<int32_t>* offsets);

}  // namespace lightloc::ops::sparse
