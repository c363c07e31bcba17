// Per-segment (per-frame) pooling over a variable number of rows: the rows of a batch of frames
// are stored one frame after another and segment s is rows [offsets[s], offsets[s+1]) (CSR).
// Sum, mean (MinkowskiGlobalAvgPooling) and max, forward and backward; deterministic (each output
// sums its rows in order, no atomics). EMPTY SEGMENTS give 0 (and argmax -1) and receive no gradient.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace lightloc::ops {

enum class SegmentReduce { Sum, Mean, Max };

// Throws InputError naming `what` unless `offsets` is a valid CSR partition of `rows` rows:
// non-empty, offsets[0] == 0, non-decreasing, last entry == rows. Call it on host offsets before
// uploading them; the shaders clamp offsets to [0, rows] so bad ones can never read out of bounds.
void checkSegmentOffsets(std::span<const int32_t> offsets, uint64_t rows, const std::string& what);

// Records out (S x C) = reduce over the rows of each segment of in (N x C). `offsets` is an I32
// 1 x (S + 1) tensor. For Max, `argmax` (I32 S x C) receives the row index of each maximum (the
// first row on ties, -1 for empty segments); it is required for Max and ignored otherwise.
// `max_binding_bytes` > 0 forces smaller row chunks than the device limits (tests).
void segmentPool(rt::Stream& stream, SegmentReduce mode, const Tensor& in, const Tensor& offsets, Tensor& out,
                 Tensor* argmax = nullptr, uint64_t max_binding_bytes = 0);

// Records grad_in (N x C) from grad_out (S x C): sum: dY[s] to every row of s; mean: dY[s]/count;
// max: dY[s][c] to row argmax[s][c] only. Rows outside every segment get 0.
void segmentPoolBackward(rt::Stream& stream, SegmentReduce mode, const Tensor& grad_out, const Tensor& offsets,
                         const Tensor* argmax, Tensor& grad_in, uint64_t max_binding_bytes = 0);

// CPU reference (double accumulation) of segmentPool on unpadded row-major data.
struct SegmentPoolResult {
  std::vector<float> out;       // S x C
  std::vector<int32_t> argmax;  // S x C, Max only
};
SegmentPoolResult segmentPoolReference(SegmentReduce mode, const std::vector<float>& in, uint64_t cols,
                                       const std::vector<int32_t>& offsets);

// CPU reference of segmentPoolBackward; `argmax` is used for Max only.
std::vector<float> segmentPoolBackwardReference(SegmentReduce mode, const std::vector<float>& grad_out, uint64_t rows,
                                                uint64_t cols, const std::vector<int32_t>& offsets,
                                                const std::vector<int32_t>& argmax);

}  // namespace lightloc::ops
