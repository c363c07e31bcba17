// What one binding of the sparse-convolution kernels may span, and the kernel-map shape check,
// shared by the convolution launcher (sparse_conv.cpp) and the weight-gradient launcher
// (sparse_conv_wgrad.cpp). Internal to ops/sparse.
#pragma once

#include "base/error.h"
#include "ops/shape_check.h"
#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"
#include "runtime/stream.h"

#include <algorithm>
#include <cstdint>
#include <string>

namespace lightloc::ops::sparse {

// Bytes one binding may span: a storage buffer, a vec4 texel binding (16-byte texels: features,
// weights) and a 32-bit texel binding (4-byte texels: kernel-map tables), each counted in its
// own element size.
struct SparseBindingLimits {
  uint64_t storage, texel, texel32;
};

// The device's limits, lowered to `override_bytes` when that is set (tests force chunking).
inline SparseBindingLimits sparseBindingLimits(const rt::Context& ctx, uint64_t override_bytes) {
  const uint64_t texels = ctx.limits().max_texel_buffer_elements;
  SparseBindingLimits l{ctx.limits().max_storage_buffer_range, texels * rt::texelBytes(rt::BindingKind::TexelVec4),
                        texels * rt::texelBytes(rt::BindingKind::TexelInt)};
  if (override_bytes) {
    l.storage = std::min(l.storage, override_bytes);
    l.texel = std::min(l.texel, override_bytes);
    l.texel32 = std::min(l.texel32, override_bytes);
  }
  return l;
}

// Rows of `row_bytes` each that fit `limit` bytes, rounded down to a multiple of `multiple`.
inline uint64_t sparseRowsPerChunk(uint64_t limit, uint64_t row_bytes, uint64_t multiple) {
  uint64_t rows = std::max<uint64_t>(limit / std::max<uint64_t>(row_bytes, 16), 1);
  if (rows >= multiple) rows = rows / multiple * multiple;
  return rows;
}

// Throws naming `op` unless `nbr` is an int32 rows x volume kernel-map table.
inline void checkKernelMap(const char* op, const Tensor& nbr, uint64_t rows, uint32_t volume) {
  requireDefined(op, nbr, "kernel map");
  if (nbr.dtype() != DType::I32 || nbr.rows() != rows || nbr.cols() != volume) {
    throw Error(std::string(op) + ": kernel map " + describe(nbr) + " must be an int32 " + std::to_string(rows) +
                " x " + std::to_string(volume) + " table");
  }
}

// Records out = the sum of `slabs` (splits stacked copies of out's shape) in slab order: the
// fixed-order reduce of both split weight gradients (shaders/sparse_sum_slabs.comp; defined in
// sparse_conv_wgrad.cpp).
void recordSlabSum(rt::Stream& stream, const Tensor& slabs, uint64_t splits, Tensor& out);

}  // namespace lightloc::ops::sparse
