// Pointwise activations over the padded storage of a tensor (rows x stride floats, as vec4):
//   op 0 relu forward:  out = max(x, 0)
//   op 1 relu backward: out = dy * (y > 0), from the forward OUTPUT y, so a ReLU fused into a GEMM
//                       epilogue is differentiated without keeping its pre-activation.
// Padding columns are written 0.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ActivationParams {
  uint count4;   // vec4 elements in this dispatch (rows * stride / 4)
  uint stride4;  // vec4 elements per row
  uint cols;     // valid columns per row
  uint op;
} p;

layout(binding = 0) uniform samplerBuffer X;  // x (forward) or dy (backward)
layout(binding = 1) uniform samplerBuffer Y;  // forward output y (backward only)
layout(binding = 2) buffer Out { vec4 out_data[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  vec4 x = texelFetch(X, int(i));
  vec4 v = p.op == 0u ? max(x, vec4(0)) : mix(vec4(0), x, greaterThan(texelFetch(Y, int(i)), vec4(0)));
  uint col = (i % p.stride4) * 4;
  out_data[i] = mix(vec4(0), v, lessThan(uvec4(col) + uvec4(0, 1, 2, 3), uvec4(p.cols)));
}
