// Per-chunk column sums for BatchNorm statistics and gradients: output row c sums rows
// [c * rows_per_chunk, (c + 1) * rows_per_chunk) of this dispatch in a fixed order; ops/reduce.cpp's
// tree then sums the chunk rows, so the statistics are deterministic. One lane per vec4 of columns.
//   MODE 0: sum of x
//   MODE 1: sum of (x - mean)^2 with mean = colsum * inv_count (two-pass variance)
//   MODE 2: sums of dy and of dy * xhat with xhat = (x - mean) * invstd (rows 0, 1 of Stats)
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform BatchNormReduceParams {
  uint rows;            // rows in this dispatch
  uint stride4;         // vec4 per row
  uint rows_per_chunk;  // rows summed into one output row
  float inv_count;      // 1 / rows of the whole batch (MODE 1)
} p;

layout(binding = 0) uniform samplerBuffer X;
#if MODE == 0
layout(binding = 1) buffer Out { vec4 out_data[]; };
#elif MODE == 1
layout(binding = 1) uniform samplerBuffer ColSum;
layout(binding = 2) buffer Out { vec4 out_data[]; };
#else
layout(binding = 1) uniform samplerBuffer DY;
layout(binding = 2) uniform samplerBuffer Stats;  // rows: mean, invstd, scale, shift
layout(binding = 3) buffer OutSum { vec4 out_sum[]; };
layout(binding = 4) buffer OutDot { vec4 out_dot[]; };
#endif

void main() {
  uint n4 = gl_WorkGroupID.x * WG + gl_LocalInvocationID.x;
  uint chunk = logicalGroupY();
  if (n4 >= p.stride4) return;
  uint r0 = chunk * p.rows_per_chunk;
  if (r0 >= p.rows) return;
  uint r1 = min(r0 + p.rows_per_chunk, p.rows);
#if MODE == 0
  vec4 sum = vec4(0);
  for (uint r = r0; r < r1; ++r) sum += texelFetch(X, int(r * p.stride4 + n4));
  out_data[chunk * p.stride4 + n4] = sum;
#elif MODE == 1
  vec4 mean = texelFetch(ColSum, int(n4)) * p.inv_count;
  vec4 sum = vec4(0);
  for (uint r = r0; r < r1; ++r) {
    vec4 d = texelFetch(X, int(r * p.stride4 + n4)) - mean;
    sum += d * d;
  }
  out_data[chunk * p.stride4 + n4] = sum;
#else
  vec4 mean = texelFetch(Stats, int(n4));
  vec4 invstd = texelFetch(Stats, int(p.stride4 + n4));
  vec4 sum = vec4(0), dot_sum = vec4(0);
  for (uint r = r0; r < r1; ++r) {
    vec4 dy = texelFetch(DY, int(r * p.stride4 + n4));
    sum += dy;
    dot_sum += dy * ((texelFetch(X, int(r * p.stride4 + n4)) - mean) * invstd);
  }
  out_sum[chunk * p.stride4 + n4] = sum;
  out_dot[chunk * p.stride4 + n4] = dot_sum;
#endif
}
