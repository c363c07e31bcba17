// The whole encoder as backbone pre-training runs it, for lightloc-bench sparse: forward and
// backward of a frame timed as a whole (the per-layer table sums layers; this includes the ReLU
// masks, the residual sums and the skipped input gradient of conv1).
#pragma once

#include "ops/sparse/coordinate_manager.h"
#include "runtime/context.h"
#include "runtime/stream.h"

#include <memory>

namespace lightloc::bench {

// Times the full-width trainable encoder (He weights) on the stride-1 map `voxels` (maps come from
// `manager`, built on first use and cached) and prints forward ms, backward ms and their ratio.
void printEncoderPass(rt::Context& ctx, ops::sparse::CoordinateManager& manager, rt::Stream& stream,
                      const std::shared_ptr<const ops::sparse::CoordinateMap>& voxels, double min_seconds);

}  // namespace lightloc::bench
