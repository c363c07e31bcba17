// How many rows one dispatch may bind, shared by the row-chunking launchers.
#pragma once

#include "runtime/context.h"

#include <algorithm>
#include <cstdint>

namespace lightloc::ops {

// Rows of a tensor with `stride` floats per row that fit one binding: both the storage-binding
// limit (outputs) and the texel-binding limit (inputs read as texels of `texel_bytes`). At least 1.
inline uint64_t rowsPerDispatch(const rt::Context& ctx, uint64_t stride, uint64_t texel_bytes = 16) {
  const uint64_t limit =
      std::min<uint64_t>(ctx.limits().max_storage_buffer_range, ctx.limits().max_texel_buffer_elements * texel_bytes);
  return std::max<uint64_t>(limit / std::max<uint64_t>(stride * 4, 16), 1);
}

}  // namespace lightloc::ops
