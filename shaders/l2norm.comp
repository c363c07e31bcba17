// Row-wise L2 normalisation as torch.nn.functional.normalize: y = x / max(||x||, eps). One
// invocation per row (rows are short: class logits, feature vectors), two passes over the row.
//   BACKWARD=0: out = y
//   BACKWARD=1: out = dx = dy / n - x * dot(x, dy) / n^3 where n = ||x|| > eps, else dy / eps
// Padding columns of x and dy are zero, so they come out zero without masking.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform L2NormParams {
  uint rows;     // rows in this dispatch
  uint stride4;  // vec4 elements per row
  float eps;
} p;

layout(binding = 0) uniform samplerBuffer X;
#if BACKWARD
layout(binding = 1) uniform samplerBuffer DY;
layout(binding = 2) buffer Out { vec4 out_data[]; };
#else
layout(binding = 1) buffer Out { vec4 out_data[]; };
#endif

void main() {
  uint row = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (row >= p.rows) return;
  uint base = row * p.stride4;
  float sq = 0.0;
#if BACKWARD
  float xdy = 0.0;
  for (uint k = 0; k < p.stride4; ++k) {
    vec4 x = texelFetch(X, int(base + k));
    sq += dot(x, x);
    xdy += dot(x, texelFetch(DY, int(base + k)));
  }
  float n = sqrt(sq);
  if (n > p.eps) {
    float along = xdy / (n * n * n);
    for (uint k = 0; k < p.stride4; ++k)
      out_data[base + k] = texelFetch(DY, int(base + k)) / n - texelFetch(X, int(base + k)) * along;
  } else {
    for (uint k = 0; k < p.stride4; ++k) out_data[base + k] = texelFetch(DY, int(base + k)) / p.eps;
  }
#else
  for (uint k = 0; k < p.stride4; ++k) {
    vec4 x = texelFetch(X, int(base + k));
    sq += dot(x, x);
  }
  float d = max(sqrt(sq), p.eps);
  for (uint k = 0; k < p.stride4; ++k) out_data[base + k] = texelFetch(X, int(base + k)) / d;
#endif
}
