// Neighbour masks of a kernel map (ops/sparse/kernel_map.cpp): masks[first + r] has bit k set when
// row r of the table has a neighbour at offset k (nbr >= 0). The host sorts rows by these masks
// (4 bytes a row instead of the whole table) to tile the convolution.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform MaskParams {
  uint rows;    // table rows in this dispatch
  uint ldn;     // ints per table row (padded)
  uint volume;  // kernel offsets per row (<= 32)
  uint first;   // mask index of the dispatch's first row
} p;

layout(binding = 0) readonly buffer Nbr { int nbr[]; };
layout(binding = 1) writeonly buffer Masks { uint masks[]; };

void main() {
  uint r = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (r >= p.rows) return;
  uint m = 0u;
  for (uint k = 0u; k < p.volume; ++k) {
    if (nbr[r * p.ldn + k] >= 0) m |= 1u << k;
  }
  masks[p.first + r] = m;
}
