// Inverted dropout: out = in * keep / (1 - p), keep = (Philox word >= threshold), where the word of
// element (row, col) comes from philoxTensorCounter(row, col / 4, stream, purpose) under the key
// {seed, step}. The backward applies the same kernel to dY: the mask is regenerated, never stored.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "philox.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform DropoutParams {
  uint count4;     // vec4 elements in this dispatch (rows * stride / 4)
  uint stride4;    // vec4 elements per row
  uint cols;       // valid columns per row
  uint row0;       // global index of the dispatch's first row (row chunking)
  uint threshold;  // drop when the word is below it: round(p * 2^32)
  float scale;     // 1 / (1 - p)
  uint stream;
  uint purpose;
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform PhiloxKeyBlock { uvec4 philox_key; };  // {seed, step, 0, 0}
layout(binding = 2) buffer Out { vec4 out_data[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint col4 = i % p.stride4;
  uvec4 words = philox4x32_10(philoxTensorCounter(p.row0 + i / p.stride4, col4, p.stream, p.purpose), philox_key.xy);
  bvec4 keep = greaterThanEqual(words, uvec4(p.threshold));
  bvec4 valid = lessThan(uvec4(col4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  vec4 v = texelFetch(In, int(i)) * p.scale;
  out_data[i] = mix(vec4(0), v, bvec4(uvec4(keep) & uvec4(valid)));
}
