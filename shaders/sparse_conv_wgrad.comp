// Weight gradient of a sparse convolution (ops/sparse/sparse_conv.cpp), TN form per offset:
//   dW[k][c][j] = sum over pairs (i, o) of offset k of in[i][c] * dY[o][j]
// A workgroup owns TM input channels of one offset and a vec4 of output channels per lane. The
// pairs come from the pair list (PAIRS: only pairs that exist, ops/sparse/pair_list.h) or from
// the kernel map's rows (a row without the offset contributes zero; with `ordered`, map row p
// belongs to output row order[p]). A round reads SG pairs, one per lane, and takes them KR at a
// time (the pairs one fetch of the subgroup covers: lane L fetches 4 channels of one of them),
// shared with subgroupShuffle. Summing more pairs before an accumulator update (4 fetches per
// group at 32 channels) measured 2.6x slower on lavapipe: it spills. Every loop unrolls, so
// every shuffle of a fetched value reads a constant lane. Pairs are
// split into `splits` fixed ranges written to separate slabs (summed afterwards in a fixed
// order): no atomics, bit-identical reruns. Pairs whose rows fall outside the bound windows of
// the input (in_first, in_count) or of dY (out_first, out_count) are skipped (chunking).
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_KHR_shader_subgroup_vote : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint SG = 8;
layout(constant_id = 1) const uint TM = 8;  // multiple of 4 dividing 4 * SG
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SparseWgradParams {
  uint rows;          // map rows (not PAIRS)
  uint cin, cout;
  uint lda, ldb, ldc, ldn;
  uint kvol;
  uint in_first, in_count;    // input rows bound
  uint out_first, out_count;  // dY rows bound
  uint splits;        // pair ranges, one slab each
  uint slab_rows;     // rows of one slab: kvol * cin
  uint accumulate;    // add to the slab instead of overwriting it
  uint mode;          // 0 map rows, 1 map rows in `order`, 2 pair list
} p;

layout(binding = 0) uniform samplerBuffer A;       // input features (window)
layout(binding = 1) uniform samplerBuffer B;       // dY rows (window)
layout(binding = 2) uniform isamplerBuffer Nbr;    // the map (rows x ldn) or the pairs (2 ints each)
layout(binding = 3) buffer COut { vec4 C[]; };     // splits slabs of (kvol * cin) x cout
layout(binding = 4) uniform isamplerBuffer Aux;    // the order (rows x 1, 4 ints a row) or the offsets

const uint MODE_ORDERED = 1u, MODE_PAIRS = 2u;
const uint T4 = TM / 4;
const uint KR = SG / T4;  // pairs one fetch of the subgroup covers

vec4 acc[TM];

void main() {
  uint lane = gl_SubgroupInvocationID;
  uint n4 = gl_WorkGroupID.x * SG + lane;
  uint tiles_c = (p.cin + TM - 1) / TM;
  uint g = logicalGroupY();
  uint split = g / (p.kvol * tiles_c);
  if (split >= p.splits) return;
  uint k = (g / tiles_c) % p.kvol;
  uint c0 = (g % tiles_c) * TM;
  uint N4 = (p.cout + 3) / 4;
  uint n4c = min(n4, N4 - 1);
  uint lda4 = p.lda / 4, ldb4 = p.ldb / 4;
  uint mt = min(c0 / 4 + lane % T4, lda4 - 1);
  for (uint i = 0; i < TM; ++i) acc[i] = vec4(0);

  bool pairs = p.mode == MODE_PAIRS;
  uint begin = pairs ? uint(texelFetch(Aux, int(k)).x) : 0u;
  uint end = pairs ? uint(texelFetch(Aux, int(k + 1)).x) : p.rows;
  uint per_split = (end - begin + p.splits - 1) / p.splits;
  uint r_begin = begin + split * per_split, r_end = min(r_begin + per_split, end);
  for (uint e0 = r_begin; e0 < r_end; e0 += SG) {
    uint e = e0 + lane;
    int idx = -1;
    uint orow = 0u;
    if (e < r_end) {
      int i, o;
      if (pairs) {
        i = texelFetch(Nbr, int(2u * e)).x;
        o = texelFetch(Nbr, int(2u * e + 1u)).x;
      } else {
        i = texelFetch(Nbr, int(e * p.ldn + k)).x;
        o = p.mode == MODE_ORDERED ? texelFetch(Aux, int(e * 4u)).x : int(e);
      }
      i -= int(p.in_first);
      o -= int(p.out_first);
      if (i >= 0 && i < int(p.in_count) && o >= 0 && o < int(p.out_count)) {
        idx = i;
        orow = uint(o);
      }
    }
    if (!subgroupAny(idx >= 0)) continue;
    for (uint g0 = 0; g0 < SG; g0 += KR) {
      if (!subgroupAny(idx >= 0 && lane >= g0 && lane < g0 + KR)) continue;
      // Lane L fetches channels c0 + 4 (L % T4) of pair g0 + L / T4 (zero where skipped).
      int row = subgroupShuffle(idx, g0 + lane / T4);
      vec4 a_reg = row >= 0 ? texelFetch(A, int(uint(row) * lda4 + mt)) : vec4(0);
      vec4 b[KR];
      // A skipped pair reads zeros on both sides: no 0 * inf from a row it does not touch.
      for (uint r = 0; r < KR; ++r) {
        b[r] = subgroupShuffle(idx, g0 + r) >= 0 ? texelFetch(B, int(subgroupShuffle(orow, g0 + r) * ldb4 + n4c))
                                                 : vec4(0);
      }
      for (uint t = 0; t < T4; ++t) {
        vec4 sx = vec4(0), sy = vec4(0), sz = vec4(0), sw = vec4(0);
        for (uint r = 0; r < KR; ++r) {
          vec4 a = subgroupShuffle(a_reg, r * T4 + t);
          sx += a.x * b[r];
          sy += a.y * b[r];
          sz += a.z * b[r];
          sw += a.w * b[r];
        }
        acc[4 * t + 0] += sx;
        acc[4 * t + 1] += sy;
        acc[4 * t + 2] += sz;
        acc[4 * t + 3] += sw;
      }
    }
  }

  if (n4 >= N4) return;
  uint ldc4 = p.ldc / 4;
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cout));
  for (uint i = 0; i < TM; ++i) {
    uint c = c0 + i;
    if (c >= p.cin) break;
    uint row = split * p.slab_rows + k * p.cin + c;
    vec4 v = acc[i];
    if (p.accumulate != 0u) v += C[row * ldc4 + n4];
    C[row * ldc4 + n4] = mix(vec4(0), v, valid);
  }
}
