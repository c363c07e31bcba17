// The epilogue of the pair-list convolution (ops/sparse/sparse_conv_pairs.cpp), after its last
// offset: C[r] = [ReLU](C[r] [+ bias]) over every row, since no single offset covers them all.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PairEpilogueParams {
  uint count4;  // texels of C (rows x ldc / 4)
  uint ldc4;    // texels per row
  uint flags;   // 1 add bias, 2 ReLU
} p;

layout(binding = 0) uniform samplerBuffer Bias;  // 1 x N, padding zero
layout(binding = 1) buffer COut { vec4 C[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.count4) return;
  vec4 v = C[e];
  if ((p.flags & 1u) != 0u) v += texelFetch(Bias, int(e % p.ldc4));
  if ((p.flags & 2u) != 0u) v = max(v, vec4(0));
  C[e] = v;
}
