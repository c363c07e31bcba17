// Fully connected layer y = x W^T + b (W stored out x in, as PyTorch does), with optional ReLU fused
// into the GEMM epilogue. Forward and backward run on the tuned GEMM (ops/gemm.h): forward NT with
// bias/ReLU in the epilogue, dX = dY W (NN, optionally masked by the previous layer's ReLU), and
// dW = dY^T X (TN) with db = column sums of dY produced by the same dispatch.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// y (rows x out) = x (rows x in) W^T + bias, then ReLU when `relu`; bias (1 x out) may be null.
void linearForward(rt::Stream& stream, const Tensor& x, const Tensor& weight, const Tensor* bias, Tensor& y,
                   bool relu = false);

// Where the backward writes; null pointers are skipped. The caller owns every tensor.
struct LinearGradients {
  Tensor* input = nullptr;         // dX (rows x in); null for a first layer
  Tensor* weight = nullptr;        // dW (out x in)
  Tensor* bias = nullptr;          // db (1 x out)
  bool accumulate_input = false;   // dX += dY W: a residual branch adds onto the skip gradient
  bool accumulate_params = false;  // dW += ..., db += ...: gradient accumulation over micro-batches
  // When x is a ReLU output, pass x: dX is zeroed where x <= 0, which is the previous layer's
  // ReLU backward fused into this GEMM (that layer then takes its gradient as already masked).
  const Tensor* input_mask = nullptr;
};

// Gradients of y = x W^T + b for dY (rows x out). With a fused ReLU, pass dY already masked by
// ops::reluBackward(dy, y).
void linearBackward(rt::Stream& stream, const Tensor& x, const Tensor& weight, const Tensor& dy,
                    const LinearGradients& grads);

// CPU reference of linearForward (double accumulation) on unpadded row-major data.
std::vector<float> linearReference(const std::vector<float>& x, const std::vector<float>& weight,
                                   const std::vector<float>* bias, uint64_t rows, uint64_t in, uint64_t out,
                                   bool relu = false);

}  // namespace lightloc::ops
