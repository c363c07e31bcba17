// Kernel map: nbr[q][k] = row of coordinate query[q] + offset_k * step in the table's map, or -1
// (ops/sparse/kernel_map.cpp). Offsets follow MinkowskiEngine's kernel_region: index k splits
// into (k % S, (k / S) % S, k / S^2) with x fastest; odd sizes centre the offsets (i - S/2).
// step is the input tensor stride, negated for the transposed map of a strided convolution.
// One invocation per element of the padded table; padding columns are written 0.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(binding = 1) uniform usamplerBuffer HashKeys;
layout(binding = 2) uniform usamplerBuffer HashValues;
#define SPARSE_LOOKUP 1
#include "sparse_key.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform KernelMapParams {
  uint rows;         // query rows in this dispatch
  uint ldn;          // ints per table row (padded)
  uint kernel_size;  // S: 1 or 3 (per axis)
  int step;          // offset scale in voxel units
  uint slot_mask;
  uint start_mask;
} p;

layout(binding = 0) uniform usamplerBuffer Query;  // rows x 4 int coordinates (b, x, y, z)
layout(binding = 3) buffer Nbr { int nbr[]; };

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.rows * p.ldn) return;
  uint q = e / p.ldn, k = e % p.ldn;
  uint S = p.kernel_size;
  if (k >= S * S * S) {
    nbr[e] = 0;
    return;
  }
  int centre = (S % 2u == 1u) ? int(S / 2u) : 0;
  ivec3 off = ivec3(int(k % S), int((k / S) % S), int(k / (S * S))) - ivec3(centre);
  ivec4 c = ivec4(texelFetch(Query, int(q)));
  nbr[e] = lookupCoordinate(uint(c.x), c.yzw + off * p.step, p.slot_mask, p.start_mask);
}
