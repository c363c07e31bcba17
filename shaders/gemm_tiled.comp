// C = op(A) * op(B) [+ C] [+ bias] [ReLU], the GPU family's GEMM (ops/gemm_tiled.cpp), the same
// operands, bindings and epilogue as shaders/gemm.comp:
//   NN: A is M x K, B is K x N        NT: A is M x K, B is N x K        TN: A is K x M, B is K x N
// A workgroup of (BM / TM) x (BN / TN) threads owns a BM x BN tile of C; each step it stages BK
// values of the reduction of A and B in shared memory (k-major, so every thread reads its TM rows
// and TN columns as vec4s; the next step's texels are fetched into registers meanwhile), and each
// thread accumulates TM x TN outputs. No subgroup operation:
// the result does not depend on the subgroup size or on how the driver splits the workgroup.
// Split-K: workgroup column x / tiles_n is a slice of k_split values of the reduction; with
// PARTIAL each slice writes its raw sums (and its share of ASums) to its own slab, and
// shaders/gemm_tiled_reduce.comp adds the slabs in slice order and applies the epilogue, so the
// result is bit-identical from run to run. Elements past K (and past a slice) are masked to zero.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;   // (BM / TM) * (BN / TN), checked by the launcher
layout(constant_id = 1) const uint BM = 32;   // tile rows (multiple of TM and of 4)
layout(constant_id = 2) const uint BN = 32;   // tile columns (multiple of TN)
layout(constant_id = 3) const uint BK = 8;    // reduction values per shared-memory step (multiple of 4)
layout(constant_id = 4) const uint TM = 4;    // rows per thread (multiple of 4)
layout(constant_id = 5) const uint TN = 4;    // columns per thread (multiple of 4)
// As in gemm.comp, optional parts are specialization constants (compiled out when unused).
layout(constant_id = 6) const uint C_PARTS = 1;         // storage bindings C spans (1..4)
layout(constant_id = 7) const bool WITH_MASK = false;   // multiply the product by (Mask > 0)
layout(constant_id = 8) const bool WITH_ASUMS = false;  // write the reduction sums of op(A)
layout(constant_id = 9) const bool PARTIAL = false;     // split-K slice sums into slabs of C0 / ASums
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GemmTiledParams {
  uint M, N, K;
  uint lda, ldb, ldc;  // row strides in floats, multiples of 4
  uint flags;          // 1: add bias[n], 2: ReLU, 4: accumulate into C (and ASums)
  uint rows_per_c;     // rows of C per binding C0..C3
  uint ldmask;         // row stride of Mask in floats
  uint row0;           // first row of this dispatch in ASums (row chunks)
  uint k_split;        // reduction values per slice (multiple of BK)
} p;

layout(binding = 0) uniform samplerBuffer A;
layout(binding = 1) uniform samplerBuffer B;
layout(binding = 2) uniform samplerBuffer Bias;
layout(binding = 3) buffer COut0 { vec4 C0[]; };
layout(binding = 4) buffer COut1 { vec4 C1[]; };
layout(binding = 5) buffer COut2 { vec4 C2[]; };
layout(binding = 6) buffer COut3 { vec4 C3[]; };
layout(binding = 7) uniform samplerBuffer Mask;
layout(binding = 8) buffer ASumsOut { float ASums[]; };

const uint FLAG_BIAS = 1u, FLAG_RELU = 2u, FLAG_ACCUMULATE = 4u;
const uint BM4 = BM / 4, BN4 = BN / 4, BK4 = BK / 4, TM4 = TM / 4, TN4 = TN / 4;
const uint RT = BM / TM;  // threads along the rows of the tile
const uint CT = BN / TN;  // threads along the columns (consecutive threads: consecutive vec4s)
const uint ASR = (BM + WG - 1) / WG;  // rows of ASums per thread

shared vec4 As[BK * BM4];  // As[k * BM4 + m / 4][m % 4] = op(A)[m0 + m][k0 + k]
shared vec4 Bs[BK * BN4];  // Bs[k * BN4 + n / 4][n % 4] = op(B)[k0 + k][n0 + n]

vec4 acc[TM][TN4];

// Zero where k + 0..3 is not below `kend`.
vec4 maskK(vec4 v, uint k, uint kend) { return mix(vec4(0), v, lessThan(uvec4(k) + uvec4(0, 1, 2, 3), uvec4(kend))); }

// The next step's tiles are fetched into registers while the current one is computed (one
// texel per `lid + t WG`); both layouts of an operand tile are BM x BK / 4 (BN x BK / 4) texels.
const uint LA = (BM * BK4 + WG - 1) / WG, LB = (BN * BK4 + WG - 1) / WG;
vec4 ra[LA], rb[LB];

void fetchTiles(uint m0, uint n0, uint k0, uint kend, uint lid) {
  uint lda4 = p.lda / 4, ldb4 = p.ldb / 4;
  for (uint t = 0; t < LA; ++t) {
    uint i = lid + t * WG;
    ra[t] = vec4(0);
#if !TRANS_A
    // A row-major M x K: a texel is 4 consecutive k of row r.
    uint r = i / BK4, k = k0 + 4 * (i % BK4);
    if (i < BM * BK4 && m0 + r < p.M && k < kend) ra[t] = maskK(texelFetch(A, int((m0 + r) * lda4 + k / 4)), k, kend);
#else
    // A row-major K x M: a texel is 4 consecutive m of row k.
    uint kr = i / BM4, mq = i % BM4;
    if (i < BK * BM4 && k0 + kr < kend && m0 + 4 * mq < p.M) ra[t] = texelFetch(A, int((k0 + kr) * lda4 + m0 / 4 + mq));
#endif
  }
  for (uint t = 0; t < LB; ++t) {
    uint i = lid + t * WG;
    rb[t] = vec4(0);
#if !TRANS_B
    // B row-major K x N: a texel is 4 consecutive n of row k.
    uint kr = i / BN4, nq = i % BN4;
    if (i < BK * BN4 && k0 + kr < kend && n0 + 4 * nq < p.N) rb[t] = texelFetch(B, int((k0 + kr) * ldb4 + n0 / 4 + nq));
#else
    // B row-major N x K: a texel is 4 consecutive k of column r.
    uint r = i / BK4, k = k0 + 4 * (i % BK4);
    if (i < BN * BK4 && n0 + r < p.N && k < kend) rb[t] = maskK(texelFetch(B, int((n0 + r) * ldb4 + k / 4)), k, kend);
#endif
  }
}

// Writes the fetched texels k-major: a texel along k is scattered over 4 rows of the tile.
void storeTiles(uint lid) {
  for (uint t = 0; t < LA; ++t) {
    uint i = lid + t * WG;
    if (i >= BM * BK4) break;
#if !TRANS_A
    uint r = i / BK4, kq = i % BK4;
    for (uint j = 0; j < 4; ++j) As[(4 * kq + j) * BM4 + r / 4][r % 4] = ra[t][j];
#else
    As[i] = ra[t];
#endif
  }
  for (uint t = 0; t < LB; ++t) {
    uint i = lid + t * WG;
    if (i >= BN * BK4) break;
#if !TRANS_B
    Bs[i] = rb[t];
#else
    uint r = i / BK4, kq = i % BK4;
    for (uint j = 0; j < 4; ++j) Bs[(4 * kq + j) * BN4 + r / 4][r % 4] = rb[t][j];
#endif
  }
}

vec4 loadC(uint row, uint n4) {
  if (C_PARTS == 1) return C0[row * (p.ldc / 4) + n4];
  uint part = row / p.rows_per_c;
  uint i = (row - part * p.rows_per_c) * (p.ldc / 4) + n4;
  if (part == 0) return C0[i];
  if (part == 1) return C1[i];
  if (part == 2) return C2[i];
  return C3[i];
}

void storeCValue(uint row, uint n4, vec4 v) {
  if (C_PARTS == 1) {
    C0[row * (p.ldc / 4) + n4] = v;
    return;
  }
  uint part = row / p.rows_per_c;
  uint i = (row - part * p.rows_per_c) * (p.ldc / 4) + n4;
  if (part == 0) C0[i] = v;
  else if (part == 1) C1[i] = v;
  else if (part == 2) C2[i] = v;
  else C3[i] = v;
}

void main() {
  uint lid = gl_LocalInvocationID.x;
  uint tiles_n = (p.N + BN - 1) / BN;
  uint slice = gl_WorkGroupID.x / tiles_n;
  uint n0 = (gl_WorkGroupID.x % tiles_n) * BN;
  uint m0 = logicalGroupY() * BM;
  if (m0 >= p.M) return;  // padding of the folded grid: the whole workgroup leaves together
  uint kbegin = slice * p.k_split;
  uint kend = min(p.K, kbegin + p.k_split);
  uint tx = lid % CT, ty = lid / CT;
  for (uint i = 0; i < TM; ++i)
    for (uint q = 0; q < TN4; ++q) acc[i][q] = vec4(0);
  float asum[ASR];
  for (uint r = 0; r < ASR; ++r) asum[r] = 0.0;
  // Only the first column of tiles sums op(A), which every column of tiles loads alike.
  bool sums = WITH_ASUMS && n0 == 0;

  if (kbegin < kend) fetchTiles(m0, n0, kbegin, kend, lid);
  for (uint k0 = kbegin; k0 < kend; k0 += BK) {
    storeTiles(lid);
    barrier();
    if (k0 + BK < kend) fetchTiles(m0, n0, k0 + BK, kend, lid);  // in flight during the math below
    for (uint k = 0; k < BK; ++k) {
      vec4 a[TM4], b[TN4];
      for (uint q = 0; q < TM4; ++q) a[q] = As[k * BM4 + ty + q * RT];
      for (uint q = 0; q < TN4; ++q) b[q] = Bs[k * BN4 + tx + q * CT];
      for (uint q = 0; q < TM4; ++q)
        for (uint j = 0; j < 4; ++j)
          for (uint c = 0; c < TN4; ++c) acc[4 * q + j][c] += a[q][j] * b[c];
    }
    if (sums) {
      for (uint r = 0; r < ASR; ++r) {
        uint m = lid + r * WG;
        if (m < BM)
          for (uint k = 0; k < BK; ++k) asum[r] += As[k * BM4 + m / 4][m % 4];
      }
    }
    barrier();
  }

  // Thread (tx, ty) owns rows 4 (ty + q RT) + j and vec4 columns tx + c CT of the tile.
  uint N4 = (p.N + 3) / 4;
  uint ldm4 = p.ldmask / 4;
  for (uint c = 0; c < TN4; ++c) {
    uint n4 = n0 / 4 + tx + c * CT;
    if (n4 >= N4) continue;
    bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N));
    vec4 bias = (!PARTIAL && (p.flags & FLAG_BIAS) != 0) ? texelFetch(Bias, int(n4)) : vec4(0);
    for (uint q = 0; q < TM4; ++q) {
      for (uint j = 0; j < 4; ++j) {
        uint row = m0 + 4 * (ty + q * RT) + j;
        if (row >= p.M) continue;
        vec4 v = acc[4 * q + j][c];
        if (PARTIAL) {
          C0[(slice * p.M + row) * (p.ldc / 4) + n4] = mix(vec4(0), v, valid);
          continue;
        }
        if (WITH_MASK) v *= vec4(greaterThan(texelFetch(Mask, int(row * ldm4 + n4)), vec4(0)));
        if ((p.flags & FLAG_ACCUMULATE) != 0) v += loadC(row, n4);
        v += bias;
        if ((p.flags & FLAG_RELU) != 0) v = max(v, vec4(0));
        storeCValue(row, n4, mix(vec4(0), v, valid));  // padding columns stay zero
      }
    }
  }
  if (sums) {
    for (uint r = 0; r < ASR; ++r) {
      uint m = m0 + lid + r * WG;
      if (lid + r * WG >= BM || m >= p.M) continue;
      if (PARTIAL) {
        ASums[slice * p.M + m] = asum[r];
      } else {
        uint i = p.row0 + m;
        ASums[i] = (p.flags & FLAG_ACCUMULATE) != 0 ? ASums[i] + asum[r] : asum[r];
      }
    }
  }
}
