// Exclusive prefix sum of 32-bit counts in three passes (ops/sparse/prefix_sum.cpp); integer
// sums are exact, so the result is deterministic whatever the schedule:
//   PASS 1: block_sums[b] = sum of counts in block b (one invocation per block)
//   PASS 2: one invocation scans block_sums in place and writes the total (at most 32,768 blocks:
//           lavapipe ends a shader's loops silently after 65,535 iterations in all, so the
//           launcher scans more blocks than that by scanning the block sums themselves)
//   PASS 3: out[i] = block_sums[b] + sum of the counts before i within its block
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(constant_id = 1) const uint BLOCK = 64;  // counts per block
layout(local_size_x_id = 0) in;

layout(push_constant) uniform ScanParams {
  uint count;   // counts
  uint blocks;  // (count + BLOCK - 1) / BLOCK
} p;

layout(binding = 0) buffer Counts { uint counts[]; };
layout(binding = 1) buffer BlockSums { uint block_sums[]; };
layout(binding = 2) buffer Out { uint out_data[]; };
layout(binding = 3) buffer Total { uint total; };

void main() {
  uint b = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
#if PASS == 2
  if (b != 0u) return;
  uint running = 0u;
  for (uint i = 0u; i < p.blocks; ++i) {
    uint v = block_sums[i];
    block_sums[i] = running;
    running += v;
  }
  total = running;
#else
  if (b >= p.blocks) return;
  uint begin = b * BLOCK, end = min(begin + BLOCK, p.count);
#if PASS == 1
  uint sum = 0u;
  for (uint i = begin; i < end; ++i) sum += counts[i];
  block_sums[b] = sum;
#else
  uint running = block_sums[b];
  for (uint i = begin; i < end; ++i) {
    uint v = counts[i];
    out_data[i] = running;
    running += v;
  }
#endif
#endif
}
