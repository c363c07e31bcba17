// Row gather and its deterministic backward, one invocation per output vec4.
//   SCATTER=0 (gather):      out[i] = in[index[i]]
//   SCATTER=1 (scatter-add): out[j] (+)= sum of in[sources[s]] for s in [offsets[j], offsets[j+1]),
//                            the CSR inverse of index (ascending i within each j), so repeated
//                            indices are summed in a fixed order without atomics.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform GatherParams {
  uint count4;      // vec4 elements of the output in this dispatch (rows * stride / 4)
  uint stride4;     // vec4 elements per row (input and output)
  uint row0;        // global index of the dispatch's first output row (row chunking)
  uint accumulate;  // scatter: add onto the output instead of overwriting it
} p;

layout(binding = 0) uniform samplerBuffer In;  // bound whole: rows are read at random
#if SCATTER
layout(binding = 1) uniform isamplerBuffer Offsets;  // source_rows + 1 entries
layout(binding = 2) uniform isamplerBuffer Sources;  // one entry per gathered row
layout(binding = 3) buffer Out { vec4 out_data[]; };
#else
layout(binding = 1) uniform isamplerBuffer Index;
layout(binding = 2) buffer Out { vec4 out_data[]; };
#endif

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count4) return;
  uint row = p.row0 + i / p.stride4;
  uint col4 = i % p.stride4;
#if SCATTER
  int first = texelFetch(Offsets, int(row)).x;
  int last = texelFetch(Offsets, int(row) + 1).x;
  vec4 sum = vec4(0);
  for (int s = first; s < last; ++s) sum += texelFetch(In, texelFetch(Sources, s).x * int(p.stride4) + int(col4));
  out_data[i] = p.accumulate != 0u ? out_data[i] + sum : sum;
#else
  out_data[i] = texelFetch(In, texelFetch(Index, int(row)).x * int(p.stride4) + int(col4));
#endif
}
