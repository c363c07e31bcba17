// Per-segment lower median (torch.median: element (n - 1) / 2 of the sorted segment) of a value
// vector, e.g. a frame's per-voxel L1 losses for RSD. One workgroup per segment: a radix select
// over the order-preserving 32-bit key of each float finds, bit by bit from the top, the largest
// key t with #{key < t} <= (n - 1) / 2, which is the wanted element's key. Counts are integers
// (subgroup shuffle butterfly, then one shared slot per subgroup), so the result is exact and
// deterministic; the input is only read (32 passes over the segment). Empty segments give NaN.
// lavapipe stops any invocation after 65,535 loop iterations in total (LP_MAX_TGSI_LOOP_ITERATIONS),
// so the launcher widens the workgroup (WG lanes share a segment) as the value count grows.
#version 450
#extension GL_KHR_shader_subgroup_basic : require
#extension GL_KHR_shader_subgroup_shuffle : require
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 8;    // lanes per segment, a multiple of SG
layout(constant_id = 1) const uint SG = 8;    // subgroup size (queried)
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SegmentMedianParams {
  uint segments;
  uint count;  // values (offsets are clamped to [0, count])
} p;

layout(binding = 0) uniform samplerBuffer Values;    // R32F
layout(binding = 1) uniform isamplerBuffer Offsets;  // segments + 1 entries
layout(binding = 2) buffer Out { float median[]; };

shared uint subgroup_counts[WG / SG];

// Unsigned key with the same order as the floats (negatives reversed below the positives).
uint orderedKey(float f) {
  uint u = floatBitsToUint(f);
  return (u & 0x80000000u) != 0u ? ~u : u | 0x80000000u;
}

float fromOrderedKey(uint k) { return uintBitsToFloat((k & 0x80000000u) != 0u ? k & 0x7fffffffu : ~k); }

void main() {
  uint s = logicalGroupLinear();
  if (s >= p.segments) return;  // uniform over the workgroup
  uint lane = gl_LocalInvocationID.x;
  uint lo = uint(clamp(texelFetch(Offsets, int(s)).x, 0, int(p.count)));
  uint hi = uint(clamp(texelFetch(Offsets, int(s + 1)).x, int(lo), int(p.count)));
  if (hi == lo) {
    if (lane == 0u) median[s] = uintBitsToFloat(0x7fc00000u);
    return;
  }
  uint rank = (hi - lo - 1u) / 2u;
  uint answer = 0u;
  for (int b = 31; b >= 0; --b) {
    uint t = answer | (1u << uint(b));
    uint below = 0u;
    for (uint i = lo + lane; i < hi; i += WG) below += orderedKey(texelFetch(Values, int(i)).x) < t ? 1u : 0u;
    for (uint o = SG / 2u; o > 0u; o /= 2u) below += subgroupShuffleXor(below, o);
    if (lane % SG == 0u) subgroup_counts[lane / SG] = below;
    barrier();
    below = 0u;
    for (uint g = 0; g < WG / SG; ++g) below += subgroup_counts[g];
    barrier();  // every lane has read the counts before the next bit overwrites them
    if (below <= rank) answer = t;
  }
  if (lane == 0u) median[s] = fromOrderedKey(answer);
}
