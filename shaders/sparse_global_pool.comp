// Global pooling per batch element (ops/sparse/sparse_pooling.cpp): out[b] = mean (or MAX: max)
// of the feature rows [offsets[b], offsets[b + 1]); rows are summed in order, so the result is
// deterministic. An empty batch element gives zeros.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GlobalPoolParams {
  uint batches;
  uint stride4;  // texels per row, input and output
  uint cols;     // valid columns (padding stays zero)
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform usamplerBuffer Offsets;  // batches + 1 row offsets
layout(binding = 2) buffer Out { vec4 out_data[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.batches * p.stride4) return;
  uint b = e / p.stride4, c4 = e % p.stride4;
  uint begin = texelFetch(Offsets, int(b)).x, end = texelFetch(Offsets, int(b + 1u)).x;
  vec4 v = vec4(0);
#if MAX
  if (begin < end) v = texelFetch(In, int(begin * p.stride4 + c4));
  for (uint r = begin + 1u; r < end; ++r) v = max(v, texelFetch(In, int(r * p.stride4 + c4)));
#else
  for (uint r = begin; r < end; ++r) v += texelFetch(In, int(r * p.stride4 + c4));
  if (end > begin) v /= float(end - begin);
#endif
  bvec4 valid = lessThan(uvec4(c4 * 4u) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  out_data[e] = mix(vec4(0), v, valid);
}
