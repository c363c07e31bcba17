// Inverted dropout for training (at inference dropout is the identity: do not call it). The mask is
// drawn from Philox-4x32-10 keyed by {seed, step} and the element's (row, col), so the same key
// gives the same mask on every device, and the backward regenerates it instead of storing it.
#pragma once

#include "ops/philox.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <vector>

namespace lightloc::ops {

// Dropout probability and where its mask comes from.
struct DropoutOptions {
  float p = 0.5f;       // probability of zeroing an element, in [0, 1)
  RandomStream random;  // key {seed, step} and the layer's stream id
};

// out = in * mask / (1 - p) (same shapes; out may alias in). InputError when p is outside [0, 1).
void dropoutForward(rt::Stream& stream, const Tensor& in, Tensor& out, const DropoutOptions& options);
// dX = dY * mask / (1 - p) with the forward's mask (same options, same key contents).
void dropoutBackward(rt::Stream& stream, const Tensor& dy, Tensor& dx, const DropoutOptions& options);

// The drop threshold of probability p: an element is dropped when its Philox word is below it.
uint32_t dropoutThreshold(float p);
// True when element (row, col) is kept under `key` (the device's decision, bit for bit).
bool dropoutKeeps(PhiloxKey key, uint32_t stream, float p, uint64_t row, uint64_t col);
// CPU reference of dropoutForward on unpadded row-major data.
std::vector<float> dropoutReference(const std::vector<float>& in, uint64_t rows, uint64_t cols, PhiloxKey key,
                                    uint32_t stream, float p);

}  // namespace lightloc::ops
