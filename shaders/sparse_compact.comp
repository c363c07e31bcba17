// Compaction passes of a coordinate-map build (ops/sparse/coordinate_map.cpp):
//   FLAGS:   flags[i] = 1 when source row i is its key's representative (the smallest row)
//   SCATTER: representative i writes its coordinate to output row rows[i] (the exclusive prefix
//            sum of the flags, i.e. the order of first occurrence), records i as that row's
//            source, and turns its slot's value from a source row into the output row.
#version 450
#extension GL_GOOGLE_include_directive : require
#include "common.glsl"
#include "sparse_key.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform CompactParams {
  uint count;    // source rows (capacity when limited)
  uint limited;  // FLAGS: rows from Limit.device_rows on are unused capacity (flag 0)
} p;

layout(binding = 0) buffer Slots { uint slots[]; };
layout(binding = 1) buffer Values { uint values[]; };
layout(binding = 2) buffer Flags { uint flags[]; };
#if !SCATTER
layout(binding = 3) readonly buffer Limit { uint device_rows; };
#endif
#if SCATTER
layout(binding = 3) buffer Rows { uint rows[]; };
layout(binding = 4) buffer Keys { uint64_t keys[]; };
layout(binding = 5) buffer CoordsOut { ivec4 coords_out[]; };
layout(binding = 6) buffer SourceOut { ivec4 source_out[]; };  // rows x 1 int tensor: one texel per row
#endif

const uint NO_SLOT = 0xFFFFFFFFu;

void main() {
  uint i = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (i >= p.count) return;
#if SCATTER
  if (flags[i] == 0u) return;
  uint s = slots[i];
  uint r = rows[i];
  coords_out[r] = unpackKey(keys[s]);
  source_out[r] = ivec4(int(i), 0, 0, 0);
  values[s] = r;
#else
  if (p.limited != 0u && i >= device_rows) {
    flags[i] = 0u;
    return;
  }
  uint s = slots[i];
  flags[i] = (s != NO_SLOT && values[s] == i) ? 1u : 0u;
#endif
}
