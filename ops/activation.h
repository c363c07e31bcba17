// ReLU and the gradient plumbing of residual connections. ReLU's backward takes the forward OUTPUT
// (y > 0 exactly where x > 0), so a ReLU fused into a GEMM epilogue (ops/nn/linear.h) or into
// BatchNorm (ops/batchnorm.h) can be differentiated without storing pre-activations.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <vector>

namespace lightloc::ops {

// y = max(x, 0) (same shapes; y may alias x).
void reluForward(rt::Stream& stream, const Tensor& x, Tensor& y);
// dX = dY * (y > 0), where y is the forward output (same shapes; dx may alias dy).
void reluBackward(rt::Stream& stream, const Tensor& dy, const Tensor& y, Tensor& dx);

// Backward of a residual add out = a + b (forward: ops::add): both inputs receive dOut unchanged,
// so a branch's input gradient is accumulated into the other's: into += grad. Linear's backward
// can accumulate directly instead (LinearGradients::accumulate_input).
void accumulateGradient(rt::Stream& stream, const Tensor& grad, Tensor& into);

// CPU references used by the tests.
std::vector<float> reluReference(const std::vector<float>& x);
std::vector<float> reluBackwardReference(const std::vector<float>& dy, const std::vector<float>& y);

}  // namespace lightloc::ops
