// Column sums: out[c][n] = sum of in[r][n] over rows r of chunk c (rows_per_chunk rows each).
// One lane per vec4 of columns; rows are summed in a fixed order, so results are deterministic.
// ops/reduce.cpp applies it repeatedly until one row remains.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ReduceColsParams {
  uint rows;            // rows of the input
  uint stride4;         // vec4 per row, input and output
  uint rows_per_chunk;  // rows summed by one output row
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) buffer Out { vec4 out_data[]; };

void main() {
  uint n4 = gl_WorkGroupID.x * WG + gl_LocalInvocationID.x;
  uint chunk = logicalGroupY();
  if (n4 >= p.stride4) return;
  uint r0 = chunk * p.rows_per_chunk;
  if (r0 >= p.rows) return;
  uint r1 = min(r0 + p.rows_per_chunk, p.rows);
  vec4 sum = vec4(0);
  for (uint r = r0; r < r1; ++r) sum += texelFetch(In, int(r * p.stride4 + n4));
  out_data[chunk * p.stride4 + n4] = sum;
}
