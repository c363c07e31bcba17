// Row sums: out[r] = sum over the valid columns of in[r]. One invocation per row.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ReduceRowsParams {
  uint rows;
  uint stride4;
  uint cols;
} p;

layout(binding = 0) uniform samplerBuffer In;
layout(binding = 1) buffer Out { float out_data[]; };

void main() {
  uint r = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (r >= p.rows) return;
  vec4 sum = vec4(0);
  uint full4 = p.cols / 4;
  for (uint c4 = 0; c4 < full4; ++c4) sum += texelFetch(In, int(r * p.stride4 + c4));
  uint rem = p.cols - full4 * 4;
  if (rem > 0) {
    vec4 v = texelFetch(In, int(r * p.stride4 + full4));
    sum += mix(vec4(0), v, lessThan(uvec4(0, 1, 2, 3), uvec4(rem)));
  }
  out_data[r] = (sum.x + sum.y) + (sum.z + sum.w);
}
