// General matrix multiply on the device: C = op(A) * op(B) [+ C] [+ bias] [ReLU], fp32.
// Tuned per device through specialization constants (gemmTiles in ops/gemm.cpp); large operands are
// processed in chunks that respect the device's binding limits.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/kernel_profile.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops {

// Which operands are transposed. NN: A is M x K, B is K x N. NT: A is M x K, B is N x K (so
// C = A * B^T, the Linear forward with W stored out x in). TN: A is K x M, B is K x N (C = A^T * B,
// the weight gradient).
enum class Transpose { NN, NT, TN };

// "NN", "NT" or "TN", for labels and messages.
const char* transposeName(Transpose t);

// Optional fused epilogue, applied in this order: mask, accumulate, bias, ReLU.
struct GemmEpilogue {
  const Tensor* bias = nullptr;  // 1 x N, added to every row
  bool relu = false;
  bool accumulate = false;  // C += result instead of C = result (a_sums too)
  // M x N: the product is zeroed where mask <= 0 (the ReLU backward of the layer whose output the
  // mask is), so a Linear's input gradient comes out already masked for the layer before it.
  const Tensor* mask = nullptr;
  // 1 x M: receives sum_k op(A)[m][k] (the column sums of dY in the weight gradient dY^T X, i.e.
  // the bias gradient), computed from the A values the kernel loads anyway.
  Tensor* a_sums = nullptr;
};

// Tile configuration: SG lanes (the subgroup size) per workgroup, TM output rows per workgroup.
struct GemmTiles {
  uint32_t subgroup = 8;
  uint32_t rows = 8;
};

// How TN (C = A^T B) or NT (C = A B^T) runs: its own kernel, or a transpose of the transposed
// operand (A for TN, B for NT) followed by the NN kernel.
enum class GemmPath { Auto, Direct, Transpose };
using TnPath = GemmPath;

// Per-call options; defaults come from the device.
struct GemmOptions {
  GemmTiles tiles{0, 0};           // {0, 0}: the device's tuned tiles
  uint64_t max_binding_bytes = 0;  // 0: device limits; smaller values force chunking (tests)
  uint64_t tn_k_chunk = 0;         // TN: rows of the reduction per dispatch (0: the device's tuned value)
  // Auto: on CPU devices transpose + NN in chunks of the reduction (the NN kernel is faster
  // there), except a fused ReLU over more than one chunk; elsewhere the direct kernel.
  TnPath tn_path = TnPath::Auto;
  // Auto: on CPU devices B^T (K x N, one scratch tensor) + NN from kNtTransposeMinRows rows of C
  // on, where the transpose costs under a percent of the product; elsewhere the direct kernel.
  GemmPath nt_path = GemmPath::Auto;
  // Kernel family: Auto follows the device (rt::kernelProfile: subgroup kernels on CPU devices,
  // the shared-memory tiled kernels of ops/gemm_tiled.h elsewhere; LIGHTLOC_KERNELS overrides).
  rt::KernelFamily kernel = rt::KernelFamily::Auto;
  rt::GemmTile tile{};   // tiled family: the tile ({} = the device's row of the tile table)
  uint32_t split_k = 0;  // tiled family: slices of the reduction (0: chosen for the device)
};

// Rows of C from which NT runs as transpose + NN on CPU devices (GemmOptions::nt_path).
constexpr uint64_t kNtTransposeMinRows = 256;

// Records C = op(A) op(B) with the epilogue into `stream`. C must already have the output shape.
// One dispatch whenever the operands fit: A and B are texel bindings, and C spans up to four
// storage bindings; larger operands (or a long TN reduction) are split into several dispatches.
// The tiled family adds a fixed-order reduce dispatch when it splits the reduction (split-K).
void gemm(rt::Stream& stream, Transpose t, const Tensor& a, const Tensor& b, Tensor& c,
          const GemmEpilogue& epilogue = {}, const GemmOptions& options = {});

// The tuned tiles on the context's device (today the same for every transpose).
GemmTiles gemmTiles(const rt::Context& context, Transpose t);
// The tuned TN reduction chunk (rows of A and B per dispatch) on the context's device; 0 = unchunked.
uint64_t gemmTnChunk(const rt::Context& context);

// 2 * M * N * K.
inline double gemmFlops(uint64_t m, uint64_t n, uint64_t k) { return 2.0 * double(m) * double(n) * double(k); }

// CPU reference with double accumulation on unpadded row-major data; `c` holds the old C when
// accumulating. Shapes follow the same convention as gemm().
void gemmReference(Transpose t, uint64_t m, uint64_t n, uint64_t k, const std::vector<float>& a,
                   const std::vector<float>& b, std::vector<float>& c, const std::vector<float>* bias = nullptr,
                   bool relu = false, bool accumulate = false, const std::vector<float>* mask = nullptr);
// CPU reference of GemmEpilogue::a_sums: sum_k op(A)[m][k] for m < M (double accumulation).
std::vector<float> gemmASumsReference(Transpose t, uint64_t m, uint64_t k, const std::vector<float>& a);

}  // namespace lightloc::ops
