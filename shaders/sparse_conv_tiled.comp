// Sparse convolution, the GPU family's output-stationary implicit GEMM (ops/sparse/sparse_conv.cpp),
// same bindings, parameters and semantics as shaders/sparse_conv.comp:
//   out[o] = [out[o] +] [bias +] sum_k in[nbr[o][k]] * W[k]      (W[k]: Cin x Cout rows of W)
// A workgroup owns TR output rows (8-16, whatever the subgroup size) x BN4 vec4s of output
// channels; thread (cx, cy) owns vec4 column cx over the RPT rows cy, cy + TR / RPT, ... For each
// offset the tile's map entries are read once into shared memory (an offset no row uses is
// skipped by the whole workgroup), then the gathered input rows and the weight rows are staged in
// shared memory CK4 vec4s of channels at a time. No subgroup operation, no atomics: each output is
// written once, in a fixed summation order.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;   // BN4 * TR / RPT, checked by the launcher
layout(constant_id = 1) const uint TR = 16;   // output rows per workgroup
layout(constant_id = 2) const uint BN4 = 16;  // vec4s of output channels per workgroup
layout(constant_id = 3) const uint RPT = 4;   // rows per thread (divides TR)
layout(constant_id = 4) const uint CK4 = 4;   // vec4s of input channels staged per step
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
const uint RS = TR / RPT;  // thread rows; thread row cy owns tile rows cy + i RS

shared int row_base[TR];        // texel index of each tile row's neighbour for this offset, -1: none
shared vec4 As[TR * CK4];       // As[r * CK4 + q]: channels 4 (c0 + q) .. of tile row r's neighbour
shared vec4 Bs[4 * CK4 * BN4];  // Bs[c * BN4 + j]: weight row (channel c0 * 4 + c), vec4 column j

void main() {
  uint lid = gl_LocalInvocationID.x;
  uint cx = lid % BN4, cy = lid / BN4;
  uint m0 = logicalGroupY() * TR;
  if (m0 >= p.M) return;  // padding of the folded grid: the whole workgroup leaves together
  uint N4 = (p.N + 3) / 4;
  uint n4 = gl_WorkGroupID.x * BN4 + cx;
  uint lda4 = p.lda / 4, ldb4 = p.ldb / 4;
  uint CIN4 = (p.cin + 3) / 4;
  bool mirror = (p.flags & FLAG_MIRROR) != 0;
  vec4 acc[RPT];
  for (uint i = 0; i < RPT; ++i) acc[i] = vec4(0);

  for (uint k = 0; k < p.kvol; ++k) {
    barrier();  // every thread has finished with the previous offset's row_base
    for (uint r = lid; r < TR; r += WG) {
      uint row = m0 + r;
      int idx = -1;
      if (row < p.M) idx = texelFetch(Nbr, int(row * p.ldn + (mirror ? p.kvol - 1 - k : k))).x - int(p.in_first);
      row_base[r] = (idx >= 0 && idx < int(p.in_count)) ? idx * int(lda4) : -1;
    }
    barrier();
    bool any_row = false;
    for (uint r = 0; r < TR; ++r) any_row = any_row || row_base[r] >= 0;
    if (!any_row) continue;  // the same answer in every thread: uniform
    uint wrow = k * p.cin;
    for (uint c0 = 0; c0 < CIN4; c0 += CK4) {
      for (uint i = lid; i < TR * CK4; i += WG) {
        uint r = i / CK4, q = i % CK4;
        int base = row_base[r];
        // Padding channels of A are zero (ops/tensor/tensor.h); texels past the row are not read.
        As[i] = (base >= 0 && c0 + q < CIN4) ? texelFetch(A, base + int(c0 + q)) : vec4(0);
      }
      for (uint i = lid; i < 4 * CK4 * BN4; i += WG) {
        uint c = c0 * 4 + i / BN4, j = gl_WorkGroupID.x * BN4 + i % BN4;
        // W rows past cin belong to the next offset: zero.
        Bs[i] = (c < p.cin && j < N4) ? texelFetch(B, int((wrow + c) * ldb4 + j)) : vec4(0);
      }
      barrier();
      for (uint q = 0; q < CK4; ++q) {
        vec4 b0 = Bs[(4 * q + 0) * BN4 + cx], b1 = Bs[(4 * q + 1) * BN4 + cx];
        vec4 b2 = Bs[(4 * q + 2) * BN4 + cx], b3 = Bs[(4 * q + 3) * BN4 + cx];
        for (uint i = 0; i < RPT; ++i) {
          vec4 a = As[(cy + i * RS) * CK4 + q];
          acc[i] += a.x * b0 + a.y * b1 + a.z * b2 + a.w * b3;
        }
      }
      barrier();
    }
  }

  if (n4 >= N4) return;
  uint ldc4 = p.ldc / 4;
  vec4 bias = (p.flags & FLAG_BIAS) != 0 ? texelFetch(Bias, int(n4)) : vec4(0);
  bvec4 valid = lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.N));
  bool ordered = (p.flags & FLAG_ORDERED) != 0;
  for (uint i = 0; i < RPT; ++i) {
    uint pos = m0 + cy + i * RS;
    if (pos >= p.M) continue;
    uint row = ordered ? uint(texelFetch(Order, int(pos * 4)).x) : pos;
    vec4 v = acc[i];
    if ((p.flags & FLAG_ACCUMULATE) != 0) v += C[row * ldc4 + n4];
    v += bias;
    if ((p.flags & FLAG_RELU) != 0) v = max(v, vec4(0));
    C[row * ldc4 + n4] = mix(vec4(0), v, valid);
  }
}
