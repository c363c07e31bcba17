// C = op(A) * op(B) [+ C] [+ bias] [ReLU], row-major fp32, one shader for the three transposes:
//   NN: A is M x K, B is K x N        NT: A is M x K, B is N x K        TN: A is K x M, B is K x N
// Built for lavapipe first (../shared/reference/lavapipe-perf.md): one subgroup
// per workgroup, each lane owns a vec4 of output columns over TM rows; A and B are read through
// uniform texel buffers, A is fetched cooperatively and shared with subgroupShuffle (never
// subgroupBroadcast, never shared memory). Rows are padded to a multiple of 4 floats and the
// padding is zero (ops/tensor/tensor.h); the K tail is still masked so that padding never matters.
// C is one storage binding: a larger output is several dispatches of rows (ops/gemm.cpp; one
// dispatch over several bindings ran 10 % slower on lavapipe); the epilogue can multiply by a ReLU mask
// (Mask > 0: the ReLU backward of this product's consumer) and write the reduction sums of op(A)
// (ASums[m] = sum_k op(A)[m][k]: a Linear's bias gradient rides along its weight gradient).
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint SG = 8;  // lanes per workgroup == subgroup size (queried)
layout(constant_id = 1) const uint TM = 8;  // output rows per workgroup (NN/NT: any; TN: multiple of 4)
// The epilogue's optional parts are specialization constants, not flags: lavapipe executes both
// sides of a uniform branch, so a part the pipeline does not use must not be compiled in.
layout(constant_id = 2) const bool WITH_MASK = false;   // multiply the product by (Mask > 0)
layout(constant_id = 3) const bool WITH_ASUMS = false;  // write the reduction sums of op(A)
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GemmParams {
  uint M, N, K;
  uint lda, ldb, ldc;  // row strides in floats, multiples of 4
  uint flags;          // 1: add bias[n], 2: ReLU, 4: accumulate into C (and ASums)
  uint ldmask;         // row stride of Mask in floats
  uint row0;           // first row of this dispatch in ASums (row chunks)
} p;

layout(binding = 0) uniform samplerBuffer A;
layout(binding = 1) uniform samplerBuffer B;
layout(binding = 2) uniform samplerBuffer Bias;
layout(binding = 3) buffer COut { vec4 C[]; };
layout(binding = 4) uniform samplerBuffer Mask;
layout(binding = 5) buffer ASumsOut { float ASums[]; };

const uint FLAG_BIAS = 1u, FLAG_RELU = 2u, FLAG_ACCUMULATE = 4u;

// Writes (or accumulates) one reduction sum of op(A); only the first column of workgroups does.
void storeASum(uint m, float v) {
  if (!WITH_ASUMS || gl_WorkGroupID.x != 0 || m >= p.M) return;
  uint i = p.row0 + m;
  ASums[i] = (p.flags & FLAG_ACCUMULATE) != 0 ? ASums[i] + v : v;
}

vec4 acc[TM];

#if !TRANS_A
const uint RA = (TM + SG - 1) / SG;  // rounds of the cooperative A fetch

// Lane `lane` fetches 4 consecutive k values (texel kb) of rows m0 + lane + r * SG.
void fetchA(uint m0, uint lane, uint kb, out vec4 a_reg[RA]) {
  uint lda4 = p.lda / 4;
  for (uint r = 0; r < RA; ++r) {
    uint row = min(m0 + lane + r * SG, p.M - 1);
    a_reg[r] = texelFetch(A, int(row * lda4 + kb));
  }
}
#endif

#if !TRANS_A
// NN/NT: lane `lane` summed rows m0 + lane + r * SG of A; rows past the tile belong to the next one.
void storeRowSums(uint m0, uint lane, vec4 asum[RA]) {
  for (uint r = 0; r < RA; ++r) {
    uint i = lane + r * SG;
    if (i < TM) storeASum(m0 + i, dot(asum[r], vec4(1)));
  }
}
#endif

void storeC(uint m0, uint n4) {
  uint N4 = (p.N + 3) / 4;
  if (n4 >= N4) return;
  uint ldm4 = p.ldmask / 4;
  vec4 bias = (p.flags & FLAG_BIAS) != 0 ? texelFetch(Bias, int(n4)) : vec4(0);
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N));
  for (uint i = 0; i < TM; ++i) {
    uint row = m0 + i;
    if (row >= p.M) break;
    vec4 v = acc[i];
    if (WITH_MASK) v *= vec4(greaterThan(texelFetch(Mask, int(row * ldm4 + n4)), vec4(0)));
    uint at = row * (p.ldc / 4) + n4;
    if ((p.flags & FLAG_ACCUMULATE) != 0) v += C[at];
    v += bias;
    if ((p.flags & FLAG_RELU) != 0) v = max(v, vec4(0));
    C[at] = mix(vec4(0), v, valid);  // padding columns stay zero
  }
}

void main() {
  uint lane = gl_SubgroupInvocationID;
  uint n4 = gl_WorkGroupID.x * SG + lane;
  uint m0 = logicalGroupY() * TM;
  if (m0 >= p.M) return;
  uint N4 = (p.N + 3) / 4;
  uint ldb4 = p.ldb / 4;
  for (uint i = 0; i < TM; ++i) acc[i] = vec4(0);

#if !TRANS_A && !TRANS_B
  // NN: per block of 4 k, four B rows (own columns) times the shuffled A values.
  uint n4c = min(n4, N4 - 1);
  uint K4 = p.K / 4;
  vec4 a_reg[RA];
  vec4 asum[RA];
  for (uint r = 0; r < RA; ++r) asum[r] = vec4(0);
  for (uint kb = 0; kb < K4; ++kb) {
    fetchA(m0, lane, kb, a_reg);
    if (WITH_ASUMS) for (uint r = 0; r < RA; ++r) asum[r] += a_reg[r];
    uint k = kb * 4;
    vec4 b0 = texelFetch(B, int((k + 0) * ldb4 + n4c));
    vec4 b1 = texelFetch(B, int((k + 1) * ldb4 + n4c));
    vec4 b2 = texelFetch(B, int((k + 2) * ldb4 + n4c));
    vec4 b3 = texelFetch(B, int((k + 3) * ldb4 + n4c));
    for (uint i = 0; i < TM; ++i) {
      vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
      acc[i] += a.x * b0 + a.y * b1 + a.z * b2 + a.w * b3;
    }
  }
  uint rem = p.K - K4 * 4;
  if (rem > 0) {
    fetchA(m0, lane, K4, a_reg);
    uint k = K4 * 4;
    vec4 b0 = texelFetch(B, int(k * ldb4 + n4c));
    vec4 b1 = rem > 1 ? texelFetch(B, int((k + 1) * ldb4 + n4c)) : vec4(0);
    vec4 b2 = rem > 2 ? texelFetch(B, int((k + 2) * ldb4 + n4c)) : vec4(0);
    bvec4 kvalid = lessThan(uvec4(0, 1, 2, 3), uvec4(rem));
    if (WITH_ASUMS) for (uint r = 0; r < RA; ++r) asum[r] += mix(vec4(0), a_reg[r], kvalid);
    for (uint i = 0; i < TM; ++i) {
      vec4 a = mix(vec4(0), subgroupShuffle(a_reg[i / SG], i % SG), kvalid);
      acc[i] += a.x * b0 + a.y * b1 + a.z * b2;
    }
  }
  storeRowSums(m0, lane, asum);
#elif !TRANS_A && TRANS_B
  // NT: the lane's four output columns are four rows of B; dot products over blocks of 4 k.
  uint n0 = n4 * 4;
  uint r0 = min(n0 + 0, p.N - 1) * ldb4, r1 = min(n0 + 1, p.N - 1) * ldb4;
  uint r2 = min(n0 + 2, p.N - 1) * ldb4, r3 = min(n0 + 3, p.N - 1) * ldb4;
  uint K4 = (p.K + 3) / 4;
  uint rem = p.K - (K4 - 1) * 4;  // 1..4 valid k in the last block
  vec4 a_reg[RA];
  vec4 asum[RA];
  for (uint r = 0; r < RA; ++r) asum[r] = vec4(0);
  for (uint kb = 0; kb < K4; ++kb) {
    fetchA(m0, lane, kb, a_reg);
    vec4 b0 = texelFetch(B, int(r0 + kb)), b1 = texelFetch(B, int(r1 + kb));
    vec4 b2 = texelFetch(B, int(r2 + kb)), b3 = texelFetch(B, int(r3 + kb));
    if (kb + 1 == K4 && rem < 4) {
      bvec4 kvalid = lessThan(uvec4(0, 1, 2, 3), uvec4(rem));
      b0 = mix(vec4(0), b0, kvalid); b1 = mix(vec4(0), b1, kvalid);
      b2 = mix(vec4(0), b2, kvalid); b3 = mix(vec4(0), b3, kvalid);
      for (uint r = 0; r < RA; ++r) a_reg[r] = mix(vec4(0), a_reg[r], kvalid);
    }
    if (WITH_ASUMS) for (uint r = 0; r < RA; ++r) asum[r] += a_reg[r];
    for (uint i = 0; i < TM; ++i) {
      vec4 a = subgroupShuffle(a_reg[i / SG], i % SG);
      acc[i] += vec4(dot(a, b0), dot(a, b1), dot(a, b2), dot(a, b3));
    }
  }
  storeRowSums(m0, lane, asum);
#elif TRANS_A && !TRANS_B
  // TN: row k of A holds the TM output rows contiguously (T4 texels); each round the subgroup
  // fetches KR rows of A at once and every lane reads its own vec4 of row k of B.
  const uint T4 = TM / 4;
  const uint KR = SG / T4;
  uint n4c = min(n4, N4 - 1);
  uint lda4 = p.lda / 4;
  uint mt = min(m0 / 4 + lane % T4, lda4 - 1);
  uint k_full = (p.K / KR) * KR;
  vec4 asum = vec4(0);  // this lane's share of the column sums of A (its k rows, its 4 columns)
  for (uint k0 = 0; k0 < k_full; k0 += KR) {
    vec4 a_reg = texelFetch(A, int((k0 + lane / T4) * lda4 + mt));
    if (WITH_ASUMS) asum += a_reg;
    for (uint r = 0; r < KR; ++r) {
      vec4 b = texelFetch(B, int((k0 + r) * ldb4 + n4c));
      for (uint t = 0; t < T4; ++t) {
        vec4 a = subgroupShuffle(a_reg, r * T4 + t);
        acc[4 * t + 0] += a.x * b;
        acc[4 * t + 1] += a.y * b;
        acc[4 * t + 2] += a.z * b;
        acc[4 * t + 3] += a.w * b;
      }
    }
  }
  if (k_full < p.K) {
    uint ka = min(k_full + lane / T4, p.K - 1);
    vec4 a_reg = texelFetch(A, int(ka * lda4 + mt));
    if (WITH_ASUMS && k_full + lane / T4 < p.K) asum += a_reg;
    for (uint r = 0; r < KR; ++r) {
      if (k_full + r >= p.K) break;
      vec4 b = texelFetch(B, int((k_full + r) * ldb4 + n4c));
      for (uint t = 0; t < T4; ++t) {
        vec4 a = subgroupShuffle(a_reg, r * T4 + t);
        acc[4 * t + 0] += a.x * b;
        acc[4 * t + 1] += a.y * b;
        acc[4 * t + 2] += a.z * b;
        acc[4 * t + 3] += a.w * b;
      }
    }
  }
  // Lanes t, T4 + t, 2 T4 + t, ... hold the same four columns: sum them in a fixed order.
  vec4 col_sum = vec4(0);
  if (WITH_ASUMS)
    for (uint r = 0; r < KR; ++r) col_sum += subgroupShuffle(asum, r * T4 + lane % T4);
  if (WITH_ASUMS && lane < T4) {
    uint m = (m0 / 4 + lane) * 4;
    for (uint j = 0; j < 4; ++j) storeASum(m + j, col_sum[j]);
  }
#else
#error "TN and NN/NT only: TT is not needed by LightLoc"
#endif
  storeC(m0, n4);
}
