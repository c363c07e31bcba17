// Hash table storage and sizing.
#include "ops/sparse/hash_table.h"

#include "base/error.h"
#include "runtime/context.h"

#include <bit>

namespace lightloc::ops::sparse {

void requireInt64Atomics(const rt::Context& context, const char* op) {
  const rt::DeviceFeatures& f = context.description().features;
  if (!f.shader_int64 || !f.buffer_int64_atomics) {
    throw DeviceError(std::string(op) + ": device '" + context.description().name +
                      "' lacks shaderInt64 / shaderBufferInt64Atomics, which the sparse coordinate hash table needs");
  }
}

HashTable::HashTable(rt::Context& context, const std::string& name, uint64_t max_keys, const HashTableOptions& options)
    : start_mask_(options.start_mask) {
  requireInt64Atomics(context, "sparse hash table");
  if (options.capacity) {
    if (!std::has_single_bit(options.capacity)) {
      throw Error("hash table '" + name + "': capacity " + std::to_string(options.capacity) + " is not a power of two");
    }
    capacity_ = options.capacity;
  } else {
    capacity_ = std::bit_ceil(std::max<uint64_t>(2 * max_keys, 16));  // load <= 50 %
  }
  // Slot indices are 32-bit in the shaders and the key array must fit one storage binding.
  if (capacity_ > (1ull << 31) || capacity_ * 8 > context.limits().max_storage_buffer_range) {
    throw DeviceError("hash table '" + name + "': " + std::to_string(max_keys) +
                      " keys need more slots than one storage binding holds; split the input into smaller batches");
  }
  keys_ = std::make_shared<rt::Buffer>(context, capacity_ * 8, name + ".keys");
  values_ = std::make_shared<rt::Buffer>(context, capacity_ * 4, name + ".values");
}

void HashTable::recordClear(rt::Stream& stream) const {
  stream.fill(keys(), 0xFFFFFFFFu);
  stream.fill(values(), 0xFFFFFFFFu);
}

}  // namespace lightloc::ops::sparse
