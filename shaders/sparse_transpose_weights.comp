// Per-offset weight transpose for the input gradient: Wt[k * Cout + j][c] = W[k * Cin + c][j]
// (ops/sparse/sparse_conv.cpp). One invocation per output texel; padding columns are zero.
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

layout(binding = 0) uniform samplerBuffer W;  // R32F view: one float per texel
layout(binding = 1) buffer Wt { vec4 wt[]; };

void main() {
  uint ldt4 = p.ldt / 4u;
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.kernel_volume * p.cout * ldt4) return;
  uint row = e / ldt4, c0 = (e % ldt4) * 4u;
  uint k = row / p.cout, j = row % p.cout;
  vec4 v = vec4(0);
  for (uint t = 0u; t < 4u; ++t) {
    uint c = c0 + t;
    if (c < p.cin) v[t] = texelFetch(W, int((k * p.cin + c) * p.ldw + j)).x;
  }
  wt[e] = v;
}
