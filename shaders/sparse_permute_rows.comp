// Row permutation of an integer table (ops/sparse/kernel_map.cpp, the mask-ordered kernel map):
// out[q] = in[order[q]], bit for bit (int data never passes through float registers). One
// invocation per 16-byte texel of the output.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PermuteParams {
  uint rows;  // output rows
  uint ld4;   // texels per row, input and output
} p;

layout(binding = 0) readonly buffer In { uvec4 in_data[]; };
layout(binding = 1) readonly buffer Order { int order[]; };  // rows x 1 int tensor: 4 ints a row
layout(binding = 2) writeonly buffer Out { uvec4 out_data[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.rows * p.ld4) return;
  uint q = e / p.ld4, t = e % p.ld4;
  out_data[e] = in_data[uint(order[q * 4u]) * p.ld4 + t];
}
