// Row and column sums (deterministic: fixed summation order, no atomics).
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <vector>

namespace lightloc::ops {

// out (1 x cols) = sum over rows of in (rows x cols). Used for bias gradients.
void sumColumns(rt::Stream& stream, const Tensor& in, Tensor& out);
// out (1 x rows) = sum over columns of in (rows x cols).
void sumRows(rt::Stream& stream, const Tensor& in, Tensor& out);

// CPU references with double accumulation.
std::vector<float> sumColumnsReference(const std::vector<float>& in, size_t rows, size_t cols);
std::vector<float> sumRowsReference(const std::vector<float>& in, size_t rows, size_t cols);

}  // namespace lightloc::ops
