// Matrix transpose on the device (used by the GEMM's weight-gradient path on CPU devices).
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <vector>

namespace lightloc::ops {

// out (cols x rows) = in (rows x cols)^T. Each tensor must fit one binding (the Stream names a
// tensor that does not); the GEMM calls it on chunks that do.
void transpose(rt::Stream& stream, const Tensor& in, Tensor& out);

// CPU reference on unpadded row-major data.
std::vector<float> transposeReference(const std::vector<float>& in, uint64_t rows, uint64_t cols);

}  // namespace lightloc::ops
