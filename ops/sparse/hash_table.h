// A device hash table from exact 64-bit coordinate keys to 32-bit row indices (open addressing,
// linear probing, inserts by 64-bit atomicCompSwap). The key layout and the probe sequence live
// in shaders/sparse_key.glsl; this class owns the two arrays and sizes them for a load <= 50 %.
#pragma once

#include "runtime/buffer.h"
#include "runtime/stream.h"

#include <cstdint>
#include <memory>
#include <string>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops::sparse {

// Packable coordinate range (stride-1 voxel units) and batch range; mirrors sparse_key.glsl.
constexpr int32_t kAxisMin = -32768;
constexpr int32_t kAxisMax = 32767;
constexpr uint32_t kBatchLimit = 65535;  // batch indices must be below this

// Status bits a build writes; mirrors STATUS_* in shaders/sparse_key.glsl.
constexpr uint32_t kStatusOutOfRange = 1;
constexpr uint32_t kStatusTableFull = 2;

struct HashTableOptions {
  uint64_t capacity = 0;             // slots (a power of two); 0: the smallest with load <= 50 %
  uint32_t start_mask = 0xFFFFFFFF;  // test hook: masks the first probe slot to force collisions
};

class HashTable {
 public:
  HashTable() = default;
  // Allocates a table for up to `max_keys` keys; throws DeviceError without 64-bit atomics.
  HashTable(rt::Context& context, const std::string& name, uint64_t max_keys, const HashTableOptions& options);

  // Records the reset of every slot to empty (keys all ones, values all ones).
  void recordClear(rt::Stream& stream) const;

  uint64_t capacity() const { return capacity_; }
  uint32_t slotMask() const { return static_cast<uint32_t>(capacity_ - 1); }
  uint32_t startMask() const { return start_mask_; }
  // capacity 64-bit keys (two per RGBA32UI texel for lookups).
  rt::BufferView keys() const { return {keys_, 0, capacity_ * 8}; }
  // capacity 32-bit values.
  rt::BufferView values() const { return {values_, 0, capacity_ * 4}; }

 private:
  std::shared_ptr<rt::Buffer> keys_, values_;
  uint64_t capacity_ = 0;
  uint32_t start_mask_ = 0xFFFFFFFF;
};

// Throws DeviceError naming `op` unless the device has shaderInt64 and shaderBufferInt64Atomics.
void requireInt64Atomics(const rt::Context& context, const char* op);

}  // namespace lightloc::ops::sparse
