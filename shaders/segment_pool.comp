// Per-segment pooling of rows (CSR segments: segment s = rows [offsets[s], offsets[s+1])), one
// invocation per (segment, vec4 of columns), rows summed in order (deterministic). The input may
// come in row chunks (binding limits): a chunk covers rows [row0, row0 + chunk_rows) and combines
// its partial result with what earlier chunks stored (flag ACCUMULATE); the last chunk (FINISH)
// divides means by the segment's row count. Empty segments give 0 (argmax -1 for max).
//   MODE 0: sum   MODE 1: mean   MODE 2: max (first row wins ties; argmax holds its row index)
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform SegmentPoolParams {
  uint segments;
  uint rows;        // rows of the whole input (offsets are clamped to [0, rows])
  uint stride4;     // vec4 per row, input and output
  uint cols;        // valid columns
  uint row0;        // first row of this chunk
  uint chunk_rows;  // rows of this chunk
  uint flags;       // 1: ACCUMULATE (not the first chunk), 2: FINISH (the last chunk)
} p;

layout(binding = 0) uniform samplerBuffer In;       // rows [row0, row0 + chunk_rows)
layout(binding = 1) uniform isamplerBuffer Offsets;  // segments + 1 entries
layout(binding = 2) buffer Out { vec4 out_data[]; };
layout(binding = 3) buffer Argmax { ivec4 argmax_data[]; };  // MODE 2 only

const uint ACCUMULATE = 1u, FINISH = 2u;

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.segments * p.stride4) return;
  uint s = i / p.stride4, c4 = i % p.stride4;
  uint lo = uint(clamp(texelFetch(Offsets, int(s)).x, 0, int(p.rows)));
  uint hi = uint(clamp(texelFetch(Offsets, int(s + 1)).x, int(lo), int(p.rows)));
  uint a = max(lo, p.row0), b = min(hi, p.row0 + p.chunk_rows);
  bool accumulate = (p.flags & ACCUMULATE) != 0u;
  bvec4 valid = lessThan(uvec4(c4 * 4) + uvec4(0, 1, 2, 3), uvec4(p.cols));
#if MODE == 2
  vec4 best = accumulate ? out_data[i] : vec4(0);
  ivec4 arg = accumulate ? argmax_data[i] : ivec4(-1);
  // Strictly greater replaces, so ties keep the earliest row; an unset argmax (-1) takes any value.
#define VISIT(row)                                                                   \
  {                                                                                  \
    vec4 v = texelFetch(In, int(((row) - p.row0) * p.stride4 + c4));                 \
    bvec4 take = bvec4(uvec4(greaterThan(v, best)) | uvec4(equal(arg, ivec4(-1)))); \
    best = mix(best, v, take);                                                       \
    arg = mix(arg, ivec4(int(row)), take);                                           \
  }
#else
  vec4 sum = accumulate ? out_data[i] : vec4(0);
#define VISIT(row) sum += texelFetch(In, int(((row) - p.row0) * p.stride4 + c4));
#endif
  // Rows in order, 16 per loop iteration: lavapipe ends an invocation after 65,535 loop iterations
  // in all (LP_MAX_TGSI_LOOP_ITERATIONS), so unrolling lets one pass walk 16 times more rows.
  uint r = a;
  for (; r + 16u <= b; r += 16u) {
    VISIT(r) VISIT(r + 1u) VISIT(r + 2u) VISIT(r + 3u) VISIT(r + 4u) VISIT(r + 5u) VISIT(r + 6u) VISIT(r + 7u)
    VISIT(r + 8u) VISIT(r + 9u) VISIT(r + 10u) VISIT(r + 11u) VISIT(r + 12u) VISIT(r + 13u) VISIT(r + 14u)
    VISIT(r + 15u)
  }
  for (; r < b; ++r) VISIT(r)
#if MODE == 2
  out_data[i] = mix(vec4(0), best, valid);
  argmax_data[i] = mix(ivec4(0), arg, valid);
#else
#if MODE == 1
  if ((p.flags & FINISH) != 0u && hi > lo) sum /= float(hi - lo);
#endif
  out_data[i] = mix(vec4(0), sum, valid);
#endif
}
