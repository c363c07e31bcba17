// Weight gradient of a sparse convolution over a pair list, as an NN product per kernel offset
// (ops/sparse/sparse_conv_pairs_wgrad.cpp):
//   dW[k][c][j] = sum over the pairs q = (i, o) of offset k of in[i][c] * dY[o][j]
// shaders/gemm.comp's NN loop with op(A) = in^T gathered through the pairs: the reduction runs over
// the offset's pairs, 4 a step; a lane fetches the 4 pairs' values of its channel rows (scalar
// texels: in SoA a vec4 fetch costs 4 gathers anyway) and its vec4 of the 4 pairs' dY rows. The
// TN kernel this replaces (shaders/sparse_conv_wgrad.comp) ran at half the NN rate on lavapipe.
// Workgroup y = (split, offset, channel tile); a split sums its own range of the offset's pairs
// into its own slab (lavapipe ends a shader's loops silently after 65,535 iterations), the slabs
// are summed in a fixed order afterwards: no atomics, bit-identical reruns.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint SG = 8;  // lanes per workgroup == subgroup size
layout(constant_id = 1) const uint TM = 8;  // input channels (rows of dW[k]) per workgroup
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PairWgradParams {
  uint cin, cout;
  uint lda;        // row stride of `in` in floats
  uint ldb, ldc;   // row strides of dY and of the slabs in floats, multiples of 4
  uint volume;     // kernel offsets
  uint splits;     // pair ranges per offset, one slab each
  uint per_split;  // pairs of an offset one split sums (a multiple of 4)
} p;

layout(binding = 0) uniform samplerBuffer A;        // input features, one float a texel
layout(binding = 1) uniform samplerBuffer B;        // dY, vec4 texels
layout(binding = 2) uniform isamplerBuffer Pairs;   // RG32I: one texel a pair (input row, output row)
layout(binding = 3) uniform isamplerBuffer Offsets; // volume + 1 ints
layout(binding = 4) buffer COut { vec4 C[]; };      // splits slabs of (volume * cin) x cout

const uint RA = (TM + SG - 1) / SG;  // rounds of the cooperative A fetch

vec4 acc[TM];

// One reduction step over pairs q .. q + 3 (`valid` of them real; the others contribute zero).
void step(int q, uint c_lane[RA], uint n4c, uint ldb4, uint valid) {
  int src[4], dst[4];
  for (uint j = 0; j < 4; ++j) {
    ivec2 pair = texelFetch(Pairs, q + int(min(j, valid - 1))).xy;
    src[j] = pair.x * int(p.lda);
    dst[j] = pair.y * int(ldb4);
  }
  bvec4 real = lessThan(uvec4(0, 1, 2, 3), uvec4(valid));
  vec4 a_reg[RA];
  for (uint r = 0; r < RA; ++r) {
    int c = int(c_lane[r]);
    vec4 a = vec4(texelFetch(A, src[0] + c).x, texelFetch(A, src[1] + c).x, texelFetch(A, src[2] + c).x,
                  texelFetch(A, src[3] + c).x);
    a_reg[r] = mix(vec4(0), a, real);
  }
  vec4 b0 = texelFetch(B, dst[0] + int(n4c)), b1 = texelFetch(B, dst[1] + int(n4c));
  vec4 b2 = texelFetch(B, dst[2] + int(n4c)), b3 = texelFetch(B, dst[3] + int(n4c));
  for (uint i = 0; i < TM; ++i) {
    vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
    acc[i] += a.x * b0 + a.y * b1 + a.z * b2 + a.w * b3;
  }
}

void main() {
  uint lane = gl_SubgroupInvocationID;
  uint n4 = gl_WorkGroupID.x * SG + lane;
  uint tiles_c = (p.cin + TM - 1) / TM;
  uint g = logicalGroupY();
  uint split = g / (p.volume * tiles_c);
  if (split >= p.splits) return;  // padding of the folded grid
  uint k = (g / tiles_c) % p.volume;
  uint c0 = (g % tiles_c) * TM;
  uint N4 = (p.cout + 3) / 4;
  uint n4c = min(n4, N4 - 1);
  uint ldb4 = p.ldb / 4;
  int first = texelFetch(Offsets, int(k)).x, last = texelFetch(Offsets, int(k + 1)).x;
  int begin = min(first + int(split * p.per_split), last);
  int end = min(begin + int(p.per_split), last);
  uint c_lane[RA];
  for (uint r = 0; r < RA; ++r) c_lane[r] = min(c0 + lane + r * SG, p.cin - 1);
  for (uint i = 0; i < TM; ++i) acc[i] = vec4(0);

  int full = begin + ((end - begin) / 4) * 4;
  for (int q = begin; q < full; q += 4) step(q, c_lane, n4c, ldb4, 4u);
  if (full < end) step(full, c_lane, n4c, ldb4, uint(end - full));

  if (n4 >= N4) return;
  uint ldc4 = p.ldc / 4;
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cout));
  uint row0 = split * p.volume * p.cin + k * p.cin + c0;
  for (uint i = 0; i < TM; ++i) {
    if (c0 + i >= p.cin) break;
    C[(row0 + i) * ldc4 + n4] = mix(vec4(0), acc[i], valid);  // padding columns stay zero
  }
}
