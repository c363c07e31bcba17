// Philox-4x32-10, the counter-based RNG of dropout and Gaussian noise: the bit-exact C++ twin of
// shaders/philox.glsl (CPU references reproduce the device's draws), the counter layout shared by
// every random operator, and the device-side key {seed, step}.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <array>
#include <cstdint>
#include <string>

namespace lightloc::ops {

using PhiloxCounter = std::array<uint32_t, 4>;
using PhiloxKey = std::array<uint32_t, 2>;

// Ten Philox rounds of `counter` under `key` (Random123's philox4x32_10).
constexpr PhiloxCounter philox4x32_10(PhiloxCounter counter, PhiloxKey key) {
  for (int round = 0; round < 10; ++round) {
    const uint64_t p0 = uint64_t{0xD2511F53u} * counter[0];
    const uint64_t p1 = uint64_t{0xCD9E8D57u} * counter[2];
    counter = {static_cast<uint32_t>(p1 >> 32) ^ counter[1] ^ key[0], static_cast<uint32_t>(p1),
               static_cast<uint32_t>(p0 >> 32) ^ counter[3] ^ key[1], static_cast<uint32_t>(p0)};
    key = {key[0] + 0x9E3779B9u, key[1] + 0xBB67AE85u};
  }
  return counter;
}

// What a random stream is drawn for: the last counter word, so that dropout and noise under the
// same key and stream never share numbers.
enum class PhiloxPurpose : uint32_t { Bits = 0, Dropout = 1, Noise = 2 };

// Which numbers a random operator draws: the key tensor {seed, step} and a per-layer stream id.
struct RandomStream {
  const Tensor* key = nullptr;  // 1 x 2 U32 {seed, step} from makePhiloxKey(), read on the device
  uint32_t stream = 0;          // distinguishes layers that share a key
};

// The 4 random words of columns [4 * col4, 4 * col4 + 4) of `row` (mirrors philoxTensorCounter()).
inline PhiloxCounter philoxTensorWords(PhiloxKey key, uint64_t row, uint64_t col4, uint32_t stream,
                                       PhiloxPurpose purpose) {
  return philox4x32_10(
      {static_cast<uint32_t>(col4), static_cast<uint32_t>(row), stream, static_cast<uint32_t>(purpose)}, key);
}

// The random word of element (row, col) of a tensor, as the shaders draw it.
inline uint32_t philoxTensorWord(PhiloxKey key, uint64_t row, uint64_t col, uint32_t stream, PhiloxPurpose purpose) {
  return philoxTensorWords(key, row, col / 4, stream, purpose)[col % 4];
}

// A uniform float in [0, 1) from the top 24 bits of a word (mirrors philoxUniform()).
inline float philoxUniform(uint32_t word) { return static_cast<float>(word >> 8) * (1.0f / 16777216.0f); }

// Allocates the device key {seed, step}; a uniform buffer, so a recorded step can be replayed
// after setPhiloxKey() bumps the step.
Tensor makePhiloxKey(rt::Context& context, std::string name, uint32_t seed, uint32_t step);
// Uploads {seed, step} into a key made by makePhiloxKey() (synchronous).
void setPhiloxKey(Tensor& key, uint32_t seed, uint32_t step);
// Throws unless `key` is a 1 x 2 U32 tensor; `op` names the caller in the message.
void requirePhiloxKey(const char* op, const Tensor* key);
// The key {seed, step} stored in `key` (synchronous download).
PhiloxKey readPhiloxKey(const Tensor& key);

// Fills the U32 tensor `out` with raw random words: element (r, c) = philoxTensorWord(key, r, c,
// stream, Bits). Padding columns are written 0.
void randomBits(rt::Stream& stream, const RandomStream& random, Tensor& out);

}  // namespace lightloc::ops
