// The binding limits both GEMM launchers enforce (ops/gemm.cpp: the subgroup kernels,
// ops/gemm_tiled.cpp: the tiled ones) and the checks they share, each naming the tensor.
#pragma once

#include "base/error.h"
#include "ops/gemm.h"
#include "runtime/context.h"

#include <algorithm>
#include <cstdint>

namespace lightloc::ops {

// Epilogue flags of both GEMM kernels (shaders/gemm.comp and gemm_tiled*.comp read the same bits).
inline constexpr uint32_t kGemmFlagBias = 1, kGemmFlagRelu = 2, kGemmFlagAccumulate = 4;
// Storage bindings C may span in one dispatch (C0..C3 in both kernels).
inline constexpr uint64_t kGemmOutputBindings = 4;
// Iterations of a kernel's main loop per dispatch: lavapipe ends loops after 65,535.
inline constexpr uint64_t kGemmMaxLoopIterations = 32768;

struct GemmBindingLimits {
  uint64_t storage = 0;  // bytes of one storage binding (outputs)
  uint64_t texel = 0;    // bytes of one vec4-texel binding (operands)
};

// The device's limits, lowered to `max_binding_bytes` when that is set (tests force chunking).
inline GemmBindingLimits gemmBindingLimits(const rt::Context& ctx, uint64_t max_binding_bytes) {
  GemmBindingLimits l{ctx.limits().max_storage_buffer_range, ctx.limits().max_texel_buffer_elements * 16};
  if (max_binding_bytes) {
    l.storage = std::min(l.storage, max_binding_bytes);
    l.texel = std::min(l.texel, max_binding_bytes);
  }
  return l;
}

// Throws DeviceError naming the epilogue's a_sums when it exceeds one storage binding.
inline void checkGemmASums(const GemmEpilogue& e, const GemmBindingLimits& l) {
  if (e.a_sums && e.a_sums->bytes() > l.storage) {
    throw DeviceError("gemm: a_sums '" + e.a_sums->name() + "' exceeds the device's storage-binding limit");
  }
}

// The TN form's checks: C within one storage binding and the mask within one texel binding
// (DeviceError naming the tensor). Returns the rows of A and B one texel binding holds: the
// longest reduction chunk before a launcher's own caps.
inline uint64_t checkGemmTnBindings(const Tensor& a, const Tensor& b, const Tensor& c, const GemmEpilogue& e,
                                    const GemmBindingLimits& l) {
  if (c.bytes() > l.storage) {
    throw DeviceError("gemm TN: output C '" + c.name() + "' exceeds the device's storage-binding limit");
  }
  if (e.mask && e.mask->bytes() > l.texel) {
    throw DeviceError("gemm TN: mask '" + e.mask->name() + "' exceeds the device's texel-binding limit");
  }
  const uint64_t row_bytes = std::max(a.stride(), b.stride()) * 4;
  return std::max<uint64_t>(l.texel / std::max<uint64_t>(row_bytes, 16), 1);
}

// Rows per dispatch of the NN/NT forms, whose rows of A and C are independent.
struct GemmRowPlan {
  uint64_t rows_per_c = 0;  // rows of C in one storage binding
  uint64_t step = 0;        // rows of A (and of the mask) per dispatch: C over `output_bindings` bindings
};

// Checks that B fits one texel binding (DeviceError naming it) and plans the rows: both counts
// rounded down to a multiple of `multiple` where they exceed it (tile rows, or the rows that
// keep every view 256-byte aligned).
inline GemmRowPlan planGemmRows(const Tensor& a, const Tensor& b, const Tensor& c, const GemmEpilogue& e,
                                const GemmBindingLimits& l, uint64_t output_bindings, uint64_t multiple) {
  if (b.bytes() > l.texel) {
    throw DeviceError("gemm: operand B '" + b.name() + "' exceeds the device's texel-binding limit");
  }
  const auto rowsWithin = [](uint64_t limit, const Tensor& x) {
    return std::max<uint64_t>(limit / std::max<uint64_t>(x.stride() * 4, 16), 1);
  };
  const auto round = [&](uint64_t rows) { return rows >= multiple ? rows / multiple * multiple : rows; };
  GemmRowPlan plan;
  plan.rows_per_c = round(rowsWithin(l.storage, c));
  plan.step = std::min(rowsWithin(l.texel, a), output_bindings * plan.rows_per_c);
  if (e.mask) plan.step = std::min(plan.step, rowsWithin(l.texel, *e.mask));
  plan.step = round(plan.step);
  return plan;
}

}  // namespace lightloc::ops
