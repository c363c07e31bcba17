// BatchNorm elementwise passes over the padded storage (rows x stride floats, as vec4):
//   BACKWARD=0: y = x * scale + shift, then ReLU when `relu` (BatchNorm + ReLU fused)
//   BACKWARD=1: dx = scale * (dy - sum(dy) / N - xhat * sum(dy * xhat) / N), xhat = (x - mean) * invstd
// Stats rows: mean, invstd, scale, shift. Padding columns are written 0.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform BatchNormApplyParams {
  uint count4;      // vec4 elements in this dispatch (rows * stride / 4)
  uint stride4;     // vec4 elements per row
  uint cols;        // valid columns per row
  uint relu;        // forward only
  float inv_count;  // 1 / rows of the batch (backward only)
} p;

layout(binding = 0) uniform samplerBuffer X;
layout(binding = 1) uniform samplerBuffer Stats;
#if BACKWARD
layout(binding = 2) uniform samplerBuffer DY;
layout(binding = 3) uniform samplerBuffer GradSum;  // 1 x C: sum of dy over the batch
layout(binding = 4) uniform samplerBuffer GradDot;  // 1 x C: sum of dy * xhat over the batch
layout(binding = 5) buffer Out { vec4 out_data[]; };
#else
layout(binding = 2) buffer Out { vec4 out_data[]; };
#endif

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint n4 = i % p.stride4;
  vec4 x = texelFetch(X, int(i));
  vec4 scale = texelFetch(Stats, int(2 * p.stride4 + n4));
#if BACKWARD
  vec4 xhat = (x - texelFetch(Stats, int(n4))) * texelFetch(Stats, int(p.stride4 + n4));
  vec4 v = scale * (texelFetch(DY, int(i)) - texelFetch(GradSum, int(n4)) * p.inv_count -
                    xhat * (texelFetch(GradDot, int(n4)) * p.inv_count));
#else
  vec4 v = x * scale + texelFetch(Stats, int(3 * p.stride4 + n4));
  if (p.relu != 0u) v = max(v, vec4(0));
#endif
  out_data[i] = mix(vec4(0), v, lessThan(uvec4(n4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols)));
}
