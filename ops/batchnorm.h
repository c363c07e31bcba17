// BatchNorm1d over the feature columns of a rows x C tensor, as torch.nn.BatchNorm1d: training
// normalises with the batch mean and biased variance and moves the running statistics (momentum
// 0.1) towards the mean and the UNBIASED variance; inference uses the running statistics, or is
// folded into the preceding Linear. Column statistics are tree reductions in a fixed order, so
// results are bit-identical across runs. ReLU can be fused into the normalisation pass.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::ops {

// Parameters and running statistics of one BatchNorm1d; owned by the model (all 1 x C).
struct BatchNorm1d {
  Tensor gamma;  // scale (PyTorch "weight")
  Tensor beta;   // shift (PyTorch "bias")
  Tensor running_mean;
  Tensor running_var;
  float momentum = 0.1f;
  float eps = 1e-5f;

  // Features C normalised by this layer.
  uint64_t features() const { return gamma.cols(); }
  // PyTorch's initial state for `features` columns: gamma 1, beta 0, mean 0, var 1.
  static BatchNorm1d create(rt::Context& context, const std::string& name, uint64_t features);
};

// What the training forward keeps for the backward: 4 x C rows mean, invstd, scale, shift.
struct BatchNormSaved {
  Tensor stats;
};

// Training forward: y = BN(x) with batch statistics (ReLU after it when `relu`), updates the
// running statistics, fills `saved` (allocated on first use). x needs at least 2 rows.
void batchNormTrainForward(rt::Stream& stream, BatchNorm1d& bn, const Tensor& x, Tensor& y, BatchNormSaved& saved,
                           bool relu = false);
// Inference forward with the running statistics (ReLU after it when `relu`).
void batchNormInferForward(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& x, Tensor& y, bool relu = false);

// Where the backward writes; null pointers are skipped. The caller owns every tensor.
struct BatchNormGradients {
  Tensor* input = nullptr;         // dX (rows x C)
  Tensor* gamma = nullptr;         // dgamma (1 x C)
  Tensor* beta = nullptr;          // dbeta (1 x C)
  bool accumulate_params = false;  // dgamma += ..., dbeta += ... (gradient accumulation)
};

// Gradients of the training forward for dY, from its input x and `saved`. With a fused ReLU, pass
// dY already masked by ops::reluBackward(dy, y).
void batchNormBackward(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& x, const BatchNormSaved& saved,
                       const Tensor& dy, const BatchNormGradients& grads);

// Folds the inference BatchNorm into the Linear (weight out x in, bias 1 x out or null) before it:
// W' = diag(s) W, b' = s * (b - running_mean) + beta with s = gamma / sqrt(running_var + eps).
void foldBatchNorm(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& weight, const Tensor* bias,
                   Tensor& folded_weight, Tensor& folded_bias);

// Host copy of a BatchNorm1d's vectors for the CPU references.
struct BatchNormHost {
  std::vector<float> gamma, beta, running_mean, running_var;
  float momentum = 0.1f, eps = 1e-5f;
};
// Training forward reference (double accumulation); updates bn's running statistics.
std::vector<float> batchNormTrainReference(const std::vector<float>& x, uint64_t rows, uint64_t cols, BatchNormHost& bn,
                                           bool relu = false);
// Inference forward reference.
std::vector<float> batchNormInferReference(const std::vector<float>& x, uint64_t rows, uint64_t cols,
                                           const BatchNormHost& bn, bool relu = false);
// Backward reference of the training forward (no ReLU): {dx, dgamma, dbeta}.
struct BatchNormHostGradients {
  std::vector<float> input, gamma, beta;
};
BatchNormHostGradients batchNormBackwardReference(const std::vector<float>& x, const std::vector<float>& dy,
                                                  uint64_t rows, uint64_t cols, const BatchNormHost& bn);

}  // namespace lightloc::ops
