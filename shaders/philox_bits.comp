// Raw Philox words: out[r][c] = word (c % 4) of philox(philoxTensorCounter(row0 + r, c / 4, ...)).
// Exposes the generator itself, so tests can compare the device with the C++ twin bit for bit.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "philox.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PhiloxBitsParams {
  uint count4;   // uvec4 elements in this dispatch (rows * stride / 4)
  uint stride4;  // uvec4 elements per row
  uint cols;     // valid columns per row
  uint row0;     // global index of the dispatch's first row (row chunking)
  uint stream;
  uint purpose;
} p;

layout(binding = 0) uniform PhiloxKeyBlock { uvec4 philox_key; };  // {seed, step, 0, 0}
layout(binding = 1) buffer Out { uvec4 out_data[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint col4 = i % p.stride4;
  uvec4 words = philox4x32_10(philoxTensorCounter(p.row0 + i / p.stride4, col4, p.stream, p.purpose), philox_key.xy);
  bvec4 valid = lessThan(uvec4(col4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  out_data[i] = mix(uvec4(0), words, valid);
}
