// Average pooling with kernel == stride (ops/sparse/sparse_pooling.cpp), MinkowskiEngine style:
// output cell o covers the input coordinates o + i * step for i in [0, S)^3 (even-kernel offsets
// are not centred); its features are the mean over the occupied ones. Output-stationary with a
// fixed offset order (x fastest), so the result is deterministic.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(binding = 1) uniform usamplerBuffer HashKeys;
layout(binding = 2) uniform usamplerBuffer HashValues;
#define SPARSE_LOOKUP 1
#include "sparse_key.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform AvgPoolParams {
  uint rows;         // output rows
  uint stride4;      // texels per feature row
  uint kernel_size;  // S
  int step;          // input tensor stride
  uint slot_mask;
  uint start_mask;
} p;

layout(binding = 0) uniform usamplerBuffer OutCoords;  // output map coordinates
layout(binding = 3) uniform samplerBuffer In;
layout(binding = 4) buffer Out { vec4 out_data[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.rows * p.stride4) return;
  uint o = e / p.stride4, c4 = e % p.stride4;
  ivec4 c = ivec4(texelFetch(OutCoords, int(o)));
  uint S = p.kernel_size;
  vec4 sum = vec4(0);
  uint found = 0u;
  for (uint i = 0u; i < S * S * S; ++i) {
    ivec3 off = ivec3(int(i % S), int((i / S) % S), int(i / (S * S))) * p.step;
    int row = lookupCoordinate(uint(c.x), c.yzw + off, p.slot_mask, p.start_mask);
    if (row < 0) continue;
    sum += texelFetch(In, int(uint(row) * p.stride4 + c4));
    ++found;
  }
  out_data[e] = found > 0u ? sum / float(found) : vec4(0);
}
