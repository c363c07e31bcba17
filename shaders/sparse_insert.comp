// Inserts one key per source row into the hash table (ops/sparse/coordinate_map.cpp):
//   POINTS: key = (batch, floor(p / voxel_size)) for float points (one frame per dispatch)
//   COORDS: key = (b, floor(c / divisor) * divisor) for integer coordinates (strided maps)
// The slot's value becomes the smallest source row with that key (atomicMin), which makes the
// representative row, and so the later output order, independent of thread scheduling.
#version 450
#extension GL_GOOGLE_include_directive : require
#extension GL_EXT_shader_atomic_int64 : require
#include "common.glsl"
#include "sparse_key.glsl"

layout(constant_id = 0) const uint WG = 64;
layout(local_size_x_id = 0) in;

layout(push_constant) uniform InsertParams {
  uint first_row;   // global index of the dispatch's first source row
  uint count;       // rows in this dispatch
  uint stride4;     // texels per source row
  uint batch;       // POINTS: batch index of the frame
  float voxel_size; // POINTS
  int divisor;      // COORDS: output tensor stride
  uint slot_mask;   // capacity - 1
  uint start_mask;  // test hook: masks the first probe position (all ones normally)
  uint limited;     // COORDS: only the first Limit.device_rows rows exist (a map built in the same submit)
} p;

#if POINTS
layout(binding = 0) uniform samplerBuffer Source;
#else
layout(binding = 0) uniform usamplerBuffer Source;
#endif
layout(binding = 1) buffer Keys { uint64_t keys[]; };
layout(binding = 2) buffer Values { uint values[]; };
layout(binding = 3) buffer Slots { uint slots[]; };
layout(binding = 4) buffer Status { uint status_bits; uint first_bad_row; };
#if !POINTS
// The row count of the map whose rows `Source` holds, when it is built in the same submit
// (CoordinateManager::prepare): rows past it are unused capacity.
layout(binding = 5) readonly buffer Limit { uint device_rows; };
#endif

const uint NO_SLOT = 0xFFFFFFFFu;

void fail(uint bit, uint row) {
  atomicOr(status_bits, bit);
  atomicMin(first_bad_row, row);
}

void main() {
  uint local = logicalGroupLinear() * WG + gl_LocalInvocationID.x;
  if (local >= p.count) return;
  uint row = p.first_row + local;
#if POINTS
  vec3 v = floor(texelFetch(Source, int(local * p.stride4)).xyz / p.voxel_size);
  // Compared in float so that NaN and values beyond int range fail too.
  if (!(all(greaterThanEqual(v, vec3(AXIS_MIN))) && all(lessThanEqual(v, vec3(AXIS_MAX))))) {
    slots[row] = NO_SLOT;
    fail(STATUS_OUT_OF_RANGE, row);
    return;
  }
  uint batch = p.batch;
  ivec3 c = ivec3(v);
#else
  if (p.limited != 0u && local >= device_rows) {
    slots[row] = NO_SLOT;
    return;
  }
  ivec4 src = ivec4(texelFetch(Source, int(local * p.stride4)));
  uint batch = uint(src.x);
  ivec3 c = ivec3(floorDiv(src.y, p.divisor), floorDiv(src.z, p.divisor), floorDiv(src.w, p.divisor)) * p.divisor;
  if (!packable(c) || src.x < 0 || batch >= BATCH_LIMIT) {
    slots[row] = NO_SLOT;
    fail(STATUS_OUT_OF_RANGE, row);
    return;
  }
#endif
  uint64_t key = packKey(batch, c);
  uint s = hashKey(key) & p.start_mask & p.slot_mask;
  for (uint probe = 0u; probe <= p.slot_mask; ++probe) {
    uint64_t prev = atomicCompSwap(keys[s], EMPTY_KEY, key);
    if (prev == EMPTY_KEY || prev == key) {
      atomicMin(values[s], row);
      slots[row] = s;
      return;
    }
    s = (s + 1u) & p.slot_mask;
  }
  slots[row] = NO_SLOT;
  fail(STATUS_TABLE_FULL, row);
}
