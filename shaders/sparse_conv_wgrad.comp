// Weight gradient of a sparse convolution (ops/sparse/sparse_conv.cpp), TN form per offset:
//   dW[k][c][j] = sum over output rows o of in[nbr[o][k]][c] * dY[o][j]
// In the style of the TN path of shaders/gemm.comp: a workgroup owns TM input channels of one
// offset and a vec4 of output channels per lane; each round the subgroup gathers KR rows at once
// (T4 texels each) and shares them with subgroupShuffle. Rows are split into `splits` fixed
// ranges written to separate slabs (reduced afterwards in a fixed order), so nothing is summed
// atomically. Rounds where no row has the neighbour are skipped. With `ordered`, map row p
// belongs to output row order[p] (rows sorted by neighbour mask, so rounds skip together).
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
  uint rows;         // output rows (of dY and the map) in this dispatch
  uint cin, cout;
  uint lda, ldb, ldc, ldn;
  uint kvol;
  uint in_first, in_count;
  uint splits;       // row ranges, one slab each
  uint slab_rows;    // rows of one slab: kvol * cin
  uint accumulate;   // add to the slab instead of overwriting it
  uint ordered;      // map rows are permuted: dY row = order[p]
} p;

layout(binding = 0) uniform samplerBuffer A;     // input features (window)
layout(binding = 1) uniform samplerBuffer B;     // dY rows
layout(binding = 2) uniform isamplerBuffer Nbr;  // rows x ldn
layout(binding = 3) buffer COut { vec4 C[]; };   // splits slabs of (kvol * cin) x cout
layout(binding = 4) uniform isamplerBuffer Order;  // rows x 1 ints (4 per row)

vec4 acc[TM];

void main() {
  const uint T4 = TM / 4;
  const uint KR = SG / T4;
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

  uint per_split = (p.rows + p.splits - 1) / p.splits;
  uint o_begin = split * per_split, o_end = min(o_begin + per_split, p.rows);
  for (uint o0 = o_begin; o0 < o_end; o0 += KR) {
    uint o = o0 + lane / T4;
    int idx = -1;
    if (o < o_end) idx = texelFetch(Nbr, int(o * p.ldn + k)).x - int(p.in_first);
    bool ok = idx >= 0 && idx < int(p.in_count);
    if (!subgroupAny(ok)) continue;
    vec4 a_reg = ok ? texelFetch(A, int(uint(idx) * lda4 + mt)) : vec4(0);
    uint rmax = min(KR, o_end - o0);
    for (uint r = 0; r < rmax; ++r) {
      uint orow = p.ordered != 0u ? uint(texelFetch(Order, int((o0 + r) * 4)).x) : o0 + r;
      vec4 b = texelFetch(B, int(orow * ldb4 + n4c));
      for (uint t = 0; t < T4; ++t) {
        vec4 a = subgroupShuffle(a_reg, r * T4 + t);
        acc[4 * t + 0] += a.x * b;
        acc[4 * t + 1] += a.y * b;
        acc[4 * t + 2] += a.z * b;
        acc[4 * t + 3] += a.w * b;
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
