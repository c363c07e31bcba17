// The pair list of a kernel map (ops/sparse/pair_list.cpp), offset-major: the pairs (input row,
// output row) of offset k are entries [offsets[k], offsets[k + 1]) in increasing output row, so
// that the weight gradient reads only pairs that exist. Entry e of the flags is (k = e / rows,
// o = e % rows); its exclusive prefix sum (ops/sparse/prefix_sum.h) gives each pair its place.
//   FLAGS:   flags[e] = 1 when output row o has a neighbour at offset k
//   SCATTER: pairs[2 pos[e]] = that neighbour, pairs[2 pos[e] + 1] = o; offsets[k] = pos[k rows],
//            offsets[volume] = the number of pairs
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform PairListParams {
  uint rows;    // output rows of the map
  uint ldn;     // ints per map row (padded)
  uint volume;  // kernel offsets
} p;

layout(binding = 0) readonly buffer Nbr { int nbr[]; };
layout(binding = 1) buffer Flags { uint flags[]; };
#if SCATTER
layout(binding = 2) readonly buffer Positions { uint pos[]; };
layout(binding = 3) readonly buffer Total { uint total; };
layout(binding = 4) writeonly buffer Pairs { int pairs[]; };
layout(binding = 5) writeonly buffer Offsets { uint offsets[]; };
#endif

void main() {
  uint e = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (e >= p.rows * p.volume) return;
  uint k = e / p.rows, o = e % p.rows;
#if !SCATTER
  flags[e] = nbr[o * p.ldn + k] >= 0 ? 1u : 0u;
#else
  if (o == 0u) offsets[k] = pos[e];
  if (e == 0u) offsets[p.volume] = total;
  if (flags[e] != 0u) {
    pairs[2u * pos[e]] = nbr[o * p.ldn + k];
    pairs[2u * pos[e] + 1u] = int(o);
  }
#endif
}
