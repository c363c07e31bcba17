// Additive Gaussian noise: out = in + sigma * z on the first `noisy_cols` columns, out = in elsewhere.
// z comes from Box-Muller on Philox words: the pair (w0, w1) of a vec4's counter gives z0, z1 and
// (w2, w3) gives z2, z3, so each element's draw depends only on the key and its (row, col).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "philox.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform NoiseParams {
  uint count4;      // vec4 elements in this dispatch (rows * stride / 4)
  uint stride4;     // vec4 elements per row
  uint cols;        // valid columns per row
  uint row0;        // global index of the dispatch's first row (row chunking)
  uint noisy_cols;  // noise goes to columns [0, noisy_cols)
  float sigma;
  uint stream;
  uint purpose;
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) uniform PhiloxKeyBlock { uvec4 philox_key; };  // {seed, step, 0, 0}
layout(binding = 2) buffer Out { vec4 out_data[]; };

const float kTwoPi = 6.28318530717958647692;

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint col4 = i % p.stride4;
  uvec4 col = uvec4(col4 * 4) + uvec4(0, 1, 2, 3);
  vec4 v = texelFetch(In, int(i));
  if (col4 * 4 < p.noisy_cols) {
    uvec4 words = philox4x32_10(philoxTensorCounter(p.row0 + i / p.stride4, col4, p.stream, p.purpose), philox_key.xy);
    vec4 u = philoxUniform(words);
    vec2 radius = sqrt(-2.0 * log(vec2(1.0) - u.xz));  // 1 - u is in (0, 1]: log stays finite
    vec2 angle = kTwoPi * u.yw;
    vec4 z = vec4(radius.x * cos(angle.x), radius.x * sin(angle.x), radius.y * cos(angle.y), radius.y * sin(angle.y));
    v += mix(vec4(0), p.sigma * z, lessThan(col, uvec4(p.noisy_cols)));
  }
  out_data[i] = mix(vec4(0), v, lessThan(col, uvec4(p.cols)));
}
