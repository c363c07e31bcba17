// Elementwise ops over the padded storage of a tensor (rows x stride floats, as vec4):
//   op 0 fill: out = s          op 1 add: out = a + b
//   op 2 scale: out = s * a     op 3 axpy: out = out + s * a
// Inputs come through uniform texel buffers (fast on lavapipe); padding columns are written 0.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ElementwiseParams {
  uint count4;   // vec4 elements in this dispatch (rows * stride / 4)
  uint stride4;  // vec4 elements per row
  uint cols;     // valid columns per row
  uint op;
  float s;
} p;

layout(binding = 0) uniform samplerBuffer X;   // a
layout(binding = 1) uniform samplerBuffer Y;   // b
layout(binding = 2) buffer Out { vec4 out_data[]; };

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  vec4 v;
  if (p.op == 0u) {
    v = vec4(p.s);
  } else if (p.op == 1u) {
    v = texelFetch(X, int(i)) + texelFetch(Y, int(i));
  } else if (p.op == 2u) {
    v = p.s * texelFetch(X, int(i));
  } else {
    v = out_data[i] + p.s * texelFetch(X, int(i));
  }
  uint col = (i % p.stride4) * 4;
  bvec4 valid = lessThan(uvec4(col) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  out_data[i] = mix(vec4(0), v, valid);
}
