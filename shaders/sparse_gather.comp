// Row gather: out[r] = in[idx[r] - in_first] when idx[r] lies in [in_first, in_first + in_count),
// else left as is (first chunk: zero). Used by "features at coordinates"
// (ops/sparse/sparse_pooling.cpp); chunks of input rows keep every binding within the limits.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GatherParams {
  uint rows;      // output rows
  uint stride4;   // texels per row, input and output
  uint in_first;  // first input row bound
  uint in_count;  // input rows bound
  uint first_chunk;
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform isamplerBuffer Index;  // rows x 1 int tensor (4 ints per row)
layout(binding = 2) buffer Out { vec4 out_data[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.rows * p.stride4) return;
  uint r = e / p.stride4, c4 = e % p.stride4;
  int idx = texelFetch(Index, int(r * 4u)).x - int(p.in_first);
  if (idx >= 0 && idx < int(p.in_count)) {
    out_data[e] = texelFetch(In, int(uint(idx) * p.stride4 + c4));
  } else if (p.first_chunk != 0u) {
    out_data[e] = vec4(0);
  }
}
