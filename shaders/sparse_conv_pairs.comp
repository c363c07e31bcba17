// Sparse convolution over a pair list, one kernel offset per dispatch (ops/sparse/sparse_conv_pairs.cpp):
//   C[dst(q)] += A[src(q)] * W[k]      for the pairs q of offset k (ops/sparse/pair_list.h)
// Forward: src is the pair's input row, dst its output row. TRANSPOSED (the input gradient, with
// W[k]^T): src is the output row, dst the input row. Every pair computes; the output-stationary
// kernel (shaders/sparse_conv.comp) computes a whole tile of rows for an offset any of them uses,
// a third of it wasted on LiDAR maps. Within one offset each row of C is some pair's dst at most
// once (a kernel map is injective per offset, both ways), so the tiles of a dispatch write
// disjoint rows: no atomics. Offsets run one dispatch after another, so the summation order is
// fixed and reruns are bit-identical. The inner loop is shaders/gemm.comp's NN loop with A's rows
// gathered: one subgroup per workgroup, a lane owns a vec4 of output columns over TM pairs.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint SG = 8;            // lanes per workgroup == subgroup size
layout(constant_id = 1) const uint TM = 8;            // pairs per workgroup
layout(constant_id = 2) const bool TRANSPOSED = false;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PairConvParams {
  uint N;       // columns of C
  uint cin;     // columns of A (the product's reduction)
  uint lda, ldb, ldc;  // row strides in floats, multiples of 4
  uint offset;  // kernel offset k: pairs [offsets[k], offsets[k + 1]), W[k] = rows [k cin, (k+1) cin) of B
} p;

layout(binding = 0) uniform samplerBuffer A;
layout(binding = 1) uniform samplerBuffer B;
layout(binding = 2) uniform isamplerBuffer Pairs;    // 2 ints a pair: input row, output row
layout(binding = 3) uniform isamplerBuffer Offsets;  // volume + 1 ints
layout(binding = 4) buffer COut { vec4 C[]; };

const uint RA = (TM + SG - 1) / SG;  // rounds of the cooperative A fetch

vec4 acc[TM];

void main() {
  uint lane = gl_SubgroupInvocationID;
  uint n4 = gl_WorkGroupID.x * SG + lane;
  int begin = texelFetch(Offsets, int(p.offset)).x, end = texelFetch(Offsets, int(p.offset + 1)).x;
  int q0 = begin + int(logicalGroupY() * TM);
  if (q0 >= end) return;  // padding of the folded grid (shaders/sparse_conv_pairs_args.comp)
  uint count = min(uint(end - q0), TM);
  uint N4 = (p.N + 3) / 4;
  uint n4c = min(n4, N4 - 1);
  uint lda4 = p.lda / 4, ldb4 = p.ldb / 4;
  const int SRC = TRANSPOSED ? 1 : 0, DST = 1 - SRC;
  // Rows past `count` repeat the tile's first pair: computed, never stored, so the loop has no mask.
  int src[RA], dst[RA];
  for (uint r = 0; r < RA; ++r) {
    uint i = lane + r * SG;
    int q = q0 + int(i < count ? i : 0);
    src[r] = texelFetch(Pairs, 2 * q + SRC).x * int(lda4);
    dst[r] = texelFetch(Pairs, 2 * q + DST).x;
  }
  for (uint i = 0; i < TM; ++i) acc[i] = vec4(0);

  uint K4 = p.cin / 4;
  uint rem = p.cin - K4 * 4;
  uint wrow = p.offset * p.cin;
  vec4 a_reg[RA];
  for (uint kb = 0; kb < K4; ++kb) {
    for (uint r = 0; r < RA; ++r) a_reg[r] = texelFetch(A, src[r] + int(kb));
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
    for (uint r = 0; r < RA; ++r) a_reg[r] = texelFetch(A, src[r] + int(K4));
    uint c = wrow + K4 * 4;
    vec4 b0 = texelFetch(B, int(c * ldb4 + n4c));
    vec4 b1 = rem > 1 ? texelFetch(B, int((c + 1) * ldb4 + n4c)) : vec4(0);
    vec4 b2 = rem > 2 ? texelFetch(B, int((c + 2) * ldb4 + n4c)) : vec4(0);
    for (uint i = 0; i < TM; ++i) {
      vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
      acc[i] += a.x * b0 + a.y * b1 + a.z * b2;
    }
  }

  // Every lane shuffles (a subgroup operation needs all lanes); only lanes with a column store.
  uint ldc4 = p.ldc / 4;
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N));
  for (uint i = 0; i < TM; ++i) {
    int row = subgroupShuffle(dst[i / SG], i % SG);
    if (i >= count || n4 >= N4) continue;
    uint at = uint(row) * ldc4 + n4;
    C[at] = mix(vec4(0), C[at] + acc[i], valid);  // padding columns stay zero
  }
}
