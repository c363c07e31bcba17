// Gather of rows by index, out[i] = in[index[i]] (e.g. per-frame features broadcast to the frame's
// voxels), and its backward, a scatter-ADD where indices may repeat. The scatter is deterministic:
// each destination row sums its sources in ascending order through a CSR inverse of the index,
// built on the host together with the index itself.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace lightloc::ops {

// A row index and its inverse, on the device. Owns its tensors; immutable once built.
struct GatherIndex {
  Tensor index;              // 1 x n I32: output row i reads source row index[i]
  Tensor offsets;            // 1 x (source_rows + 1) I32: sources of row j are [offsets[j], offsets[j+1])
  Tensor sources;            // 1 x n I32: output rows grouped by the source row they read, ascending
  uint64_t source_rows = 0;  // rows of the gathered tensor
  // Rows gathered (n).
  uint64_t size() const { return index.defined() ? index.cols() : 0; }

  // Validates `index` (InputError naming `name` and the position of a value outside
  // [0, source_rows)), builds the inverse and uploads both.
  static GatherIndex build(rt::Context& context, const std::string& name, std::span<const int32_t> index,
                           uint64_t source_rows);
};

// out (n x cols) = rows index[0..n) of in (source_rows x cols).
void gatherRows(rt::Stream& stream, const Tensor& in, const GatherIndex& index, Tensor& out);
// Backward of gatherRows: din (source_rows x cols) (+)= sum over i with index[i] = j of dout[i];
// rows nobody gathered get 0 (or keep their value when accumulating).
void scatterAddRows(rt::Stream& stream, const Tensor& dout, const GatherIndex& index, Tensor& din,
                    bool accumulate = false);

// CPU references on unpadded row-major data (the scatter sums in double).
std::vector<float> gatherReference(const std::vector<float>& in, uint64_t cols, std::span<const int32_t> index);
std::vector<float> scatterAddReference(const std::vector<float>& dout, uint64_t cols, std::span<const int32_t> index,
                                       uint64_t source_rows);

}  // namespace lightloc::ops
