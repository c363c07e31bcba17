// Row-wise L2 normalisation, y = x / max(||x||, eps) as torch.nn.functional.normalize(x, dim=1)
// (LightLoc normalises classifier logits), with its backward.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// torch.nn.functional.normalize's default eps.
inline constexpr float kL2NormEps = 1e-12f;

// y = x / max(||x_row||, eps) per row (same shapes; y may not alias x).
void l2NormalizeForward(rt::Stream& stream, const Tensor& x, Tensor& y, float eps = kL2NormEps);
// dX for dY, from the forward INPUT x (same shapes; dx may not alias x or dy).
void l2NormalizeBackward(rt::Stream& stream, const Tensor& x, const Tensor& dy, Tensor& dx, float eps = kL2NormEps);

// CPU references (double accumulation) on unpadded row-major data.
std::vector<float> l2NormalizeReference(const std::vector<float>& x, uint64_t rows, uint64_t cols,
                                        float eps = kL2NormEps);
std::vector<float> l2NormalizeBackwardReference(const std::vector<float>& x, const std::vector<float>& dy,
                                                uint64_t rows, uint64_t cols, float eps = kL2NormEps);

}  // namespace lightloc::ops
