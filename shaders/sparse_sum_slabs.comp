// out[e] = [out[e] +] sum over s of slabs[s * count4 + e], s in increasing order: the fixed-order
// reduce of the split weight gradient (ops/sparse/sparse_conv.cpp).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SumSlabsParams {
  uint count4;  // texels per slab
  uint slabs;
} p;

layout(binding = 0) uniform samplerBuffer Slabs;
layout(binding = 1) buffer Out { vec4 out_data[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.count4) return;
  vec4 sum = vec4(0);
  for (uint s = 0u; s < p.slabs; ++s) sum += texelFetch(Slabs, int(s * p.count4 + e));
  out_data[e] = sum;
}
