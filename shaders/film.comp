// FiLM y = x * (1 + gamma) + beta and its backward, one invocation per output float (padding
// included, written 0). [gamma | beta] is one row of B (2C columns). Per op:
//   0 forward: A = x,  B = gb, out = y   (C columns)
//   1 dx:      A = dy, B = gb, out = dx  (C columns)
//   2 dgb:     A = dy, B = x,  out = dgb (2C columns: [dy * x | dy])
// Inputs are scalar texels: C is rarely a multiple of 4 in the tests and beta starts at column C.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform FilmParams {
  uint count;       // output floats in this dispatch (rows * out_stride)
  uint out_stride;  // floats per output row
  uint cols;        // C
  uint a_stride;    // floats per row of A
  uint b_stride;    // floats per row of B
  uint op;
} p;

layout(binding = 0) uniform samplerBuffer A;
layout(binding = 1) uniform samplerBuffer B;
layout(binding = 2) buffer Out { float out_data[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count) return;
  uint row = i / p.out_stride;
  uint col = i % p.out_stride;
  float v = 0.0;
  if (p.op == 0u) {
    if (col < p.cols) {
      float gamma = texelFetch(B, int(row * p.b_stride + col)).x;
      float beta = texelFetch(B, int(row * p.b_stride + p.cols + col)).x;
      v = texelFetch(A, int(row * p.a_stride + col)).x * (1.0 + gamma) + beta;
    }
  } else if (p.op == 1u) {
    if (col < p.cols) v = texelFetch(A, int(row * p.a_stride + col)).x * (1.0 + texelFetch(B, int(row * p.b_stride + col)).x);
  } else {
    if (col < p.cols) {
      v = texelFetch(A, int(row * p.a_stride + col)).x * texelFetch(B, int(row * p.b_stride + col)).x;
    } else if (col < 2u * p.cols) {
      v = texelFetch(A, int(row * p.a_stride + col - p.cols)).x;
    }
  }
  out_data[i] = v;
}
