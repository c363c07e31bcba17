// Backward of per-segment pooling, one invocation per (row, vec4 of columns) of a row chunk of dX:
//   MODE 0 sum: dX[r] = dY[s]   MODE 1 mean: dX[r] = dY[s] / count(s)
//   MODE 2 max: dX[r][c] = dY[s][c] where argmax[s][c] == r, else 0
// The row's segment s is found by binary search in the offsets (no row -> segment table needed);
// rows outside every segment get 0. Every element of dX is written once (no atomics).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SegmentPoolBackwardParams {
  uint segments;
  uint rows;        // rows of the whole dX
  uint stride4;
  uint cols;
  uint row0;        // first row of this chunk
  uint chunk_rows;
} p;

layout(binding = 0) uniform samplerBuffer GradOut;    // dY, segments x cols
layout(binding = 1) uniform isamplerBuffer Offsets;   // segments + 1 entries
layout(binding = 2) uniform usamplerBuffer Argmax;    // MODE 2: segments x cols as uvec4 (-1 = none), else unused
layout(binding = 3) buffer GradIn { vec4 grad_in[]; };  // rows [row0, row0 + chunk_rows)

int offsetAt(uint s) { return clamp(texelFetch(Offsets, int(s)).x, 0, int(p.rows)); }

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.chunk_rows * p.stride4) return;
  uint r = p.row0 + i / p.stride4, c4 = i % p.stride4;
  // Last segment s with offsets[s] <= r; empty segments before it share its offset and lose.
  uint lo = 0, hi = p.segments;  // answer in [lo, hi)
  while (hi - lo > 1u) {
    uint mid = (lo + hi) / 2u;
    if (offsetAt(mid) <= int(r)) lo = mid; else hi = mid;
  }
  uint s = lo;
  vec4 g = vec4(0);
  if (p.segments > 0u && offsetAt(s) <= int(r) && int(r) < offsetAt(s + 1)) {
    g = texelFetch(GradOut, int(s * p.stride4 + c4));
#if MODE == 1
    g /= float(offsetAt(s + 1) - offsetAt(s));
#elif MODE == 2
    uvec4 arg = texelFetch(Argmax, int(s * p.stride4 + c4));  // -1 reads as 0xffffffff: never a row
    g = mix(vec4(0), g, equal(arg, uvec4(r)));
#endif
  }
  bvec4 valid = lessThan(uvec4(c4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
  grad_in[i] = mix(vec4(0), g, valid);
}
