// Per-offset weight transpose for the input gradient: Wt[k * Cout + j][c] = W[k * Cin + c][j]
// (ops/sparse/sparse_conv.cpp). One 4 x 4 block per invocation, as shaders/transpose.comp: four vec4
// texel reads, a register transpose, four vec4 stores (a float a texel measured 4x slower on
// lavapipe). Padding columns are zero.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform TransposeParams {
  uint kernel_volume, cin, cout;
  uint ldw;  // floats per W row
  uint ldt;  // floats per Wt row
} p;

layout(binding = 0) uniform samplerBuffer W;  // RGBA32F view
layout(binding = 1) buffer Wt { vec4 wt[]; };

void main() {
  uint blocks_r = (p.cin + 3u) / 4u, blocks_c = (p.cout + 3u) / 4u;
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.kernel_volume * blocks_r * blocks_c) return;
  uint bc = e % blocks_c, br = (e / blocks_c) % blocks_r, k = e / (blocks_c * blocks_r);
  uint r0 = br * 4u, c0 = bc * 4u, ldw4 = p.ldw / 4u, ldt4 = p.ldt / 4u;
  vec4 v[4];
  for (uint j = 0u; j < 4u; ++j) {
    // Rows past cin belong to the next offset: zero.
    v[j] = r0 + j < p.cin ? texelFetch(W, int((k * p.cin + r0 + j) * ldw4 + bc)) : vec4(0);
  }
  for (uint j = 0u; j < 4u; ++j) {
    if (c0 + j >= p.cout) break;
    wt[(k * p.cout + c0 + j) * ldt4 + br] = vec4(v[0][j], v[1][j], v[2][j], v[3][j]);
  }
}
