// Concatenation along features, [A | B] -> C (LightLoc's regressor input [class channels | 512
// encoder features]), and its backward, which splits dC into dA and dB.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// out (rows x (a.cols + b.cols)) = [a | b]; a and b have the same rows.
void concatColumns(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& out);
// out (rows x out.cols) = columns [first_col, first_col + out.cols) of in.
void sliceColumns(rt::Stream& stream, const Tensor& in, uint64_t first_col, Tensor& out);
// Backward of concatColumns: left = in[:, :left.cols], right = in[:, left.cols:]; either may be
// null when its gradient is not needed (then the other's width decides the split).
void splitColumns(rt::Stream& stream, const Tensor& in, Tensor* left, Tensor* right);

// CPU reference of concatColumns on unpadded row-major data.
std::vector<float> concatReference(const std::vector<float>& a, const std::vector<float>& b, uint64_t rows,
                                   uint64_t a_cols, uint64_t b_cols);

}  // namespace lightloc::ops
