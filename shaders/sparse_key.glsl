// Exact 64-bit coordinate keys and the open-addressing hash table of ops/sparse/hash_table.h.
// A key packs (batch, x, y, z) as 16 bits each, axes offset by 32768, so x, y, z must lie in
// [-32768, 32767] and batch in [0, 65534]; all ones (batch 65535) is the empty slot. Keys are
// compared whole, never by hash: a collision only costs a longer probe.
#ifndef LIGHTLOC_SPARSE_KEY_GLSL
#define LIGHTLOC_SPARSE_KEY_GLSL

#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require

const uint64_t EMPTY_KEY = 0xFFFFFFFFFFFFFFFFUL;
const int AXIS_MIN = -32768, AXIS_MAX = 32767;
const uint BATCH_LIMIT = 65535u;  // batch indices below this; 65535 would collide with EMPTY_KEY

// Status bits written by the builders (ops/sparse/hash_table.h mirrors them).
const uint STATUS_OUT_OF_RANGE = 1u;
const uint STATUS_TABLE_FULL = 2u;

bool packable(ivec3 c) { return all(greaterThanEqual(c, ivec3(AXIS_MIN))) && all(lessThanEqual(c, ivec3(AXIS_MAX))); }

// Caller checks packable(c) and batch < BATCH_LIMIT first.
uint64_t packKey(uint batch, ivec3 c) {
  uvec3 u = uvec3(c + ivec3(32768));
  return (uint64_t(batch) << 48) | (uint64_t(u.x) << 32) | (uint64_t(u.y) << 16) | uint64_t(u.z);
}

// Inverse of packKey: (batch, x, y, z).
ivec4 unpackKey(uint64_t k) {
  return ivec4(int(uint(k >> 48)), int(uint(k >> 32) & 0xFFFFu) - 32768, int(uint(k >> 16) & 0xFFFFu) - 32768,
               int(uint(k) & 0xFFFFu) - 32768);
}

// murmur3 finalizer: spreads neighbouring coordinates over the table.
uint hashKey(uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdUL;
  k ^= k >> 33;
  k *= 0xc4ceb9fe1a85ec53UL;
  k ^= k >> 33;
  return uint(k);
}

// floor(a / d) for d > 0, toward minus infinity.
int floorDiv(int a, int d) { return a >= 0 ? a / d : -((-a + d - 1) / d); }

#ifdef SPARSE_LOOKUP
// Lookup through texel bindings (fast loads on lavapipe): HashKeys holds two keys per RGBA32UI
// texel (low word first), HashValues one row index per slot. The includer declares both and
// passes the table's slot mask and start mask (test hook that forces collisions).
int lookupRow(uint64_t key, uint slot_mask, uint start_mask) {
  uint s = hashKey(key) & start_mask & slot_mask;
  for (uint probe = 0u; probe <= slot_mask; ++probe) {
    uvec4 t = texelFetch(HashKeys, int(s >> 1));
    uvec2 w = (s & 1u) == 0u ? t.xy : t.zw;
    uint64_t k = (uint64_t(w.y) << 32) | uint64_t(w.x);
    if (k == key) return int(texelFetch(HashValues, int(s)).x);
    if (k == EMPTY_KEY) return -1;
    s = (s + 1u) & slot_mask;
  }
  return -1;
}

// Row of coordinate (batch, c) in the table, -1 when absent or not packable.
int lookupCoordinate(uint batch, ivec3 c, uint slot_mask, uint start_mask) {
  if (!packable(c) || batch >= BATCH_LIMIT) return -1;
  return lookupRow(packKey(batch, c), slot_mask, start_mask);
}
#endif

#endif
