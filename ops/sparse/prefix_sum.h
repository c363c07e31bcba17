// Deterministic exclusive prefix sum of 32-bit counts on the device (shaders/sparse_scan.comp),
// used to give the rows of a coordinate map their order of first occurrence.
#pragma once

#include "runtime/buffer.h"
#include "runtime/stream.h"

#include <cstdint>

namespace lightloc::ops::sparse {

// Records out[i] = counts[0] + ... + counts[i - 1] for i < n and *total = the sum of all n; the
// views hold n, n and 1 uint32 values. Temporaries are kept alive by the stream.
void exclusivePrefixSum(rt::Stream& stream, const rt::BufferView& counts, uint64_t n, const rt::BufferView& out,
                        const rt::BufferView& total);

}  // namespace lightloc::ops::sparse
