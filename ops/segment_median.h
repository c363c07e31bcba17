// Per-segment median of a value vector (RSD needs the median of the L1 losses of each frame's
// sampled voxels). MEDIAN = the LOWER middle element for even counts (element (n - 1) / 2 of the
// sorted segment), as torch.median. Exact (it returns one of the inputs) and deterministic.
// EMPTY SEGMENTS give NaN: no value exists, and 0 would look like a perfectly learned frame to RSD.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::ops {

// Records out (F32 1 x S) = median of values[offsets[s], offsets[s+1]) for every segment s, with
// values F32 1 x N and offsets I32 1 x (S + 1) (CSR, see ops/segment_pool.h checkSegmentOffsets).
// Floats are ordered by value (-0 before +0; NaNs after +inf or before -inf by their sign bit).
// On lavapipe at most about 1.4 million values per call (its per-invocation loop limit), else Error.
void segmentMedian(rt::Stream& stream, const Tensor& values, const Tensor& offsets, Tensor& out);

// CPU reference: std::nth_element on each segment.
std::vector<float> segmentMedianReference(const std::vector<float>& values, const std::vector<int32_t>& offsets);

}  // namespace lightloc::ops
