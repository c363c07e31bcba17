// Feature-wise linear modulation (FiLM, Perez et al. 2018), the conditioning of LightLoc's level-2
// classifier on the level-1 probabilities (paper Sec. 3.2): y = x * (1 + gamma) + beta per row and
// channel, where a hyper network emits [gamma | beta] as one rows x 2C tensor. The "1 +" makes a
// hyper network with near-zero outputs start close to the identity.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// y (rows x C) = x * (1 + gb[:, :C]) + gb[:, C:]; x rows x C, gb rows x 2C.
void filmForward(rt::Stream& stream, const Tensor& x, const Tensor& gb, Tensor& y);
// Backward of filmForward for dY (rows x C): dx = dY * (1 + gamma) (skipped when null) and
// dgb = [dY * x | dY] (skipped when null).
void filmBackward(rt::Stream& stream, const Tensor& dy, const Tensor& x, const Tensor& gb, Tensor* dx, Tensor* dgb);

// CPU references on unpadded row-major data (double arithmetic).
std::vector<float> filmReference(const std::vector<float>& x, const std::vector<float>& gb, uint64_t rows,
                                 uint64_t cols);
struct FilmGradients {
  std::vector<float> dx, dgb;
};
FilmGradients filmBackwardReference(const std::vector<float>& dy, const std::vector<float>& x,
                                    const std::vector<float>& gb, uint64_t rows, uint64_t cols);

}  // namespace lightloc::ops
