// Sparse convolution, output-stationary implicit GEMM (ops/sparse/sparse_conv.cpp):
//   out[o] = [out[o] +] [bias +] sum_k in[nbr[o][k]] * W[k]      (W[k]: Cin x Cout rows of W)
// In the style of shaders/gemm.comp: one subgroup per workgroup, each lane owns a vec4 of output
// channels over TM output rows; the TM input rows of offset k are gathered through the kernel
// map, fetched cooperatively (4 channels per lane) and shared with subgroupShuffle. An offset no
// row of the tile uses is skipped. Each output is written once, so there are no atomics and the
// summation order is fixed. The input gradient runs the same kernel with the transposed weights
// and the transposed map (MIRROR: column K-1-k of the map, the stride-1 transpose).
// in_first/in_count bind a window of input rows (chunking): neighbours outside it are skipped
// and later windows accumulate. ORDERED: map row p describes output row order[p]; the launcher
// sorts rows by their neighbour mask so that the rows of a tile skip the same offsets.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint SG = 8;
layout(constant_id = 1) const uint TM = 8;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SparseConvParams {
  uint M;         // output rows in this dispatch
  uint N;         // output channels
  uint cin;       // input channels
  uint lda, ldb, ldc, ldn;  // row strides (floats, floats, floats, ints)
  uint kvol;      // kernel volume (columns of the map used)
  uint in_first;  // first input row bound
  uint in_count;  // input rows bound
  uint flags;     // 1 bias, 2 ReLU, 4 accumulate, 8 mirror the map, 16 ordered rows
} p;

layout(binding = 0) uniform samplerBuffer A;     // input features (window)
layout(binding = 1) uniform samplerBuffer B;     // weights, (kvol * cin) x N
layout(binding = 2) uniform samplerBuffer Bias;  // 1 x N
layout(binding = 3) uniform isamplerBuffer Nbr;  // M x ldn ints: global input rows or -1
layout(binding = 4) buffer COut { vec4 C[]; };
layout(binding = 5) uniform isamplerBuffer Order;  // M x 1 ints (4 per row): output row of map row p

const uint FLAG_BIAS = 1u, FLAG_RELU = 2u, FLAG_ACCUMULATE = 4u, FLAG_MIRROR = 8u, FLAG_ORDERED = 16u;
const uint RA = (TM + SG - 1) / SG;

vec4 acc[TM];

void main() {
  uint lane = gl_SubgroupInvocationID;
  uint n4 = gl_WorkGroupID.x * SG + lane;
  uint m0 = logicalGroupY() * TM;
  if (m0 >= p.M) return;
  uint N4 = (p.N + 3) / 4;
  uint n4c = min(n4, N4 - 1);
  uint lda4 = p.lda / 4, ldb4 = p.ldb / 4;
  for (uint i = 0; i < TM; ++i) acc[i] = vec4(0);
  uint K4 = p.cin / 4;
  uint rem = p.cin - K4 * 4;
  bool mirror = (p.flags & FLAG_MIRROR) != 0;

  for (uint k = 0; k < p.kvol; ++k) {
    uint col = mirror ? p.kvol - 1 - k : k;
    int base[RA];  // texel index of the gathered row's first channel block, -1 when absent
    bool any_row = false;
    for (uint r = 0; r < RA; ++r) {
      uint row = m0 + lane + r * SG;
      int idx = -1;
      if (row < m0 + TM && row < p.M) idx = texelFetch(Nbr, int(row * p.ldn + col)).x - int(p.in_first);
      bool ok = idx >= 0 && idx < int(p.in_count);
      base[r] = ok ? idx * int(lda4) : -1;
      any_row = any_row || ok;
    }
    if (!subgroupAny(any_row)) continue;
    uint wrow = k * p.cin;
    vec4 a_reg[RA];
    for (uint kb = 0; kb < K4; ++kb) {
      for (uint r = 0; r < RA; ++r) a_reg[r] = base[r] >= 0 ? texelFetch(A, base[r] + int(kb)) : vec4(0);
      uint c = wrow + kb * 4;
      vec4 b0 = texelFetch(B, int((c + 0) * ldb4 + n4c));
      vec4 b1 = texelFetch(B, int((c + 1) * ldb4 + n4c));
      vec4 b2 = texelFetch(B, int((c + 2) * ldb4 + n4c));
      vec4 b3 = texelFetch(B, int((c + 3) * ldb4 + n4c));
      for (uint i = 0; i < TM; ++i) {
        vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
        acc[i] += a.x * b0 + a.y * b1 + a.z * b2 + a.w * b3;
      }
    }
    if (rem > 0) {
      // Padding channels of A are zero, but W rows past cin belong to the next offset: mask them.
      for (uint r = 0; r < RA; ++r) a_reg[r] = base[r] >= 0 ? texelFetch(A, base[r] + int(K4)) : vec4(0);
      uint c = wrow + K4 * 4;
      vec4 b0 = texelFetch(B, int(c * ldb4 + n4c));
      vec4 b1 = rem > 1 ? texelFetch(B, int((c + 1) * ldb4 + n4c)) : vec4(0);
      vec4 b2 = rem > 2 ? texelFetch(B, int((c + 2) * ldb4 + n4c)) : vec4(0);
      for (uint i = 0; i < TM; ++i) {
        vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
        acc[i] += a.x * b0 + a.y * b1 + a.z * b2;
      }
    }
  }

  if (n4 >= N4) return;
  uint ldc4 = p.ldc / 4;
  vec4 bias = (p.flags & FLAG_BIAS) != 0 ? texelFetch(Bias, int(n4)) : vec4(0);
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N));
  bool ordered = (p.flags & FLAG_ORDERED) != 0;
  for (uint i = 0; i < TM; ++i) {
    uint pos = m0 + i;
    if (pos >= p.M) break;
    uint row = ordered ? uint(texelFetch(Order, int(pos * 4)).x) : pos;
    vec4 v = acc[i];
    if ((p.flags & FLAG_ACCUMULATE) != 0) v += C[row * ldc4 + n4];
    v += bias;
    if ((p.flags & FLAG_RELU) != 0) v = max(v, vec4(0));
    C[row * ldc4 + n4] = mix(vec4(0), v, valid);
  }
}
