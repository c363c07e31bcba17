// The GPU family's GEMM (shaders/gemm_tiled.comp): shared-memory tiles from the device's row of
// the tile table (runtime/kernel_profile.h) and split-K, the slices summed in a fixed order by
// shaders/gemm_tiled_reduce.comp, so reruns are bit-identical. gemm() (ops/gemm.h) routes here
// when the kernel family resolves to Tiled; same operands, epilogue and chunking rules.
#pragma once

#include "ops/gemm.h"
#include "runtime/kernel_profile.h"

#include <cstdint>

namespace lightloc::ops {

// The tile gemm() uses for the tiled family: options.tile when set, else the device's.
rt::GemmTile gemmTiledTile(const rt::Context& context, const GemmOptions& options);

// Slices of the reduction the tiled family splits an m x n x k product into under `profile`
// (`requested` when not 0); at least enough that no slice loops more than lavapipe allows.
uint32_t gemmSplitK(const rt::KernelProfile& profile, const rt::GemmTile& tile, uint64_t m, uint64_t n, uint64_t k,
                    uint32_t requested = 0);

// Records the product with the tiled family; gemm() has checked the shapes and M, N > 0.
void gemmTiled(rt::Stream& stream, Transpose t, const Tensor& a, const Tensor& b, Tensor& c,
               const GemmEpilogue& epilogue, const GemmOptions& options);

}  // namespace lightloc::ops
