// Column concatenation and its backward, one invocation per output vec4.
//   JOIN=1: out[r] = [A[r] | B[r]]           (A: a_cols columns, B: b_cols columns)
//   JOIN=0: out[r][c] = A[r][first_col + c]  (a column slice: the split backward of a join)
// Inputs are read as scalar texels because a slice rarely starts on a vec4 boundary (537 = 25 + 512).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ConcatParams {
  uint count4;     // vec4 elements of the output in this dispatch (rows * stride / 4)
  uint stride4;    // vec4 elements per output row
  uint out_cols;   // valid output columns
  uint a_stride;   // floats per row of A
  uint a_cols;     // JOIN: columns taken from A; slice: first column of A taken
  uint b_stride;   // floats per row of B (JOIN only)
} p;

layout(binding = 0) uniform samplerBuffer A;
#if JOIN
layout(binding = 1) uniform samplerBuffer B;
layout(binding = 2) buffer Out { float out_data[]; };
#else
layout(binding = 1) buffer Out { float out_data[]; };
#endif

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint row = i / p.stride4;
  uint col0 = (i % p.stride4) * 4;
  for (uint j = 0; j < 4; ++j) {
    uint col = col0 + j;
    float v = 0.0;
    if (col < p.out_cols) {
#if JOIN
      v = col < p.a_cols ? texelFetch(A, int(row * p.a_stride + col)).x
                         : texelFetch(B, int(row * p.b_stride + col - p.a_cols)).x;
#else
      v = texelFetch(A, int(row * p.a_stride + p.a_cols + col)).x;
#endif
    }
    out_data[i * 4 + j] = v;
  }
}
