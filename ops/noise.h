// Additive Gaussian noise for training: N(0, sigma^2) added to the first k columns (LightLoc adds
// N(0, 0.1^2) to the class channels of the regressor input). Draws come from Philox-4x32-10 keyed
// by {seed, step} and Box-Muller, so they are reproducible on every device. The backward is the
// identity (dX = dY), so no backward function exists.
#pragma once

#include "ops/philox.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// Noise level, where it goes and where its draws come from.
struct NoiseOptions {
  float sigma = 0.1f;       // standard deviation, >= 0
  uint64_t noisy_cols = 0;  // noise goes to columns [0, noisy_cols); must be <= cols
  RandomStream random;      // key {seed, step} and the layer's stream id
  // Row index of the tensor's first row in the draw: a rank holding rows [a, b) of a batch passes
  // a, so its draws are those rows' draws in the whole batch.
  uint64_t first_row = 0;
};

// out = in + sigma * z on the first noisy_cols columns, in elsewhere (same shapes; out may alias in).
void addGaussianNoise(rt::Stream& stream, const Tensor& in, Tensor& out, const NoiseOptions& options);

// The standard normal draw of element (row, col), as the device draws it (within float rounding of
// log/sin/cos).
double gaussianNoiseDraw(PhiloxKey key, uint32_t stream, uint64_t row, uint64_t col);
// CPU reference of addGaussianNoise on unpadded row-major data.
std::vector<float> gaussianNoiseReference(const std::vector<float>& in, uint64_t rows, uint64_t cols, PhiloxKey key,
                                          const NoiseOptions& options);

}  // namespace lightloc::ops
