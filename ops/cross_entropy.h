// Softmax cross-entropy with label smoothing for the scene-region classifier (paper Eq. 2; the
// release trains with nn.CrossEntropyLoss(label_smoothing=0.1)), with the gradient wrt the logits
// and the number of correct argmax predictions; deterministic.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// The smoothing the released classifier training uses.
constexpr float kLabelSmoothing = 0.1f;

// Records, for logits (N x K) and int32 labels (I32 1 x N):
//   loss (F32 1 x 1) = mean over rows of (1 - eps) * NLL + eps * mean_c(-log softmax_c)
//   correct (I32 1 x 1) = rows whose argmax (first index on ties) equals the label
//   grad_logits (N x K, optional) = gradient of the mean loss.
// Labels must lie in [0, K): a bad label makes the loss NaN and zeroes its gradient row (the device
// cannot throw). For N = 0 the loss and count are 0.
void crossEntropy(rt::Stream& stream, const Tensor& logits, const Tensor& labels, float label_smoothing, Tensor& loss,
                  Tensor& correct, Tensor* grad_logits = nullptr);

// CPU reference (double) on unpadded row-major logits.
struct CrossEntropyResult {
  double loss = 0.0;
  int64_t correct = 0;
  std::vector<float> grad;
};
CrossEntropyResult crossEntropyReference(const std::vector<float>& logits, uint64_t rows, uint64_t cols,
                                         const std::vector<int32_t>& labels, double label_smoothing);

}  // namespace lightloc::ops
