// out (cols x rows) = in (rows x cols)^T, one 4 x 4 block per invocation: four vec4 texel reads,
// a register transpose, four vec4 stores. Padding of the output (rows beyond `rows`) is zero.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform TransposeParams {
  uint rows, cols;      // of the input
  uint in_stride4;      // vec4 per input row
  uint out_stride4;     // vec4 per output row
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) buffer Out { vec4 out_data[]; };

void main() {
  uint blocks_c = (p.cols + 3) / 4, blocks_r = (p.rows + 3) / 4;
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= blocks_c * blocks_r) return;
  uint bc = i % blocks_c, br = i / blocks_c;
  uint r0 = br * 4, c0 = bc * 4;
  vec4 v[4];
  for (uint j = 0; j < 4; ++j) {
    v[j] = r0 + j < p.rows ? texelFetch(In, int((r0 + j) * p.in_stride4 + bc)) : vec4(0);
  }
  for (uint j = 0; j < 4; ++j) {
    if (c0 + j >= p.cols) break;
    out_data[(c0 + j) * p.out_stride4 + br] = vec4(v[0][j], v[1][j], v[2][j], v[3][j]);
  }
}
