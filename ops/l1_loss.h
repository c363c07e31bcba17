// L1 regression loss of predicted scene coordinates (paper Eq. 1, models/loss.py of the release):
// per row the sum over columns of |pred - target|, then the mean over rows; deterministic.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <algorithm>
#include <cstdint>
#include <vector>

namespace lightloc::ops {

// Records row_loss (1 x N) = sum_c |pred - target| per row, mean_loss (1 x 1) = mean of row_loss,
// and, when grad_pred is given, grad_pred (N x D) = sign(pred - target) / N (0 where equal), the
// gradient of the mean. pred and target are N x D. For N = 0 the mean is 0 (PyTorch gives NaN).
void l1Loss(rt::Stream& stream, const Tensor& pred, const Tensor& target, Tensor& row_loss, Tensor& mean_loss,
            Tensor* grad_pred = nullptr);

// CPU reference (double accumulation) on unpadded row-major data.
struct L1LossResult {
  std::vector<float> row_loss;
  double mean = 0.0;
  std::vector<float> grad;
};
L1LossResult l1LossReference(const std::vector<float>& pred, const std::vector<float>& target, uint64_t rows,
                             uint64_t cols);

// Loop iterations one lane may spend in a loss reduction pass: lavapipe ends an invocation after
// 65,535 loop iterations in all (LP_MAX_TGSI_LOOP_ITERATIONS, shared by every loop of the shader).
constexpr uint64_t kLossLoopBudget = 50000;

// Rows summed by one invocation of the first reduction pass, for rows costing `iterations_per_row`
// loop iterations each: enough that about 4096 partial sums remain for the one-subgroup second
// pass, at least 32, and never beyond kLossLoopBudget. Shared by the loss reductions.
inline uint64_t lossRowsPerInvocation(uint64_t rows, uint64_t iterations_per_row) {
  const uint64_t cap = std::max<uint64_t>(kLossLoopBudget / iterations_per_row, 1);
  return std::min(cap, std::max<uint64_t>(32, (rows + 4095) / 4096));
}

}  // namespace lightloc::ops
