// Sparse 3-D convolution with MinkowskiEngine semantics, forward and backward, deterministic:
//   out[o] = bias + sum_k in[o + offset_k * s_in] W[k],   W[k] = rows [k Cin, (k+1) Cin) of W,
// weights stored [K][Cin][Cout], i.e. a (K Cin) x Cout Tensor (K = 27 for kernel size 3, 1 for
// kernel size 1). Output coordinates: the input map (stride 1) or its stride-2 map. A 1x1 stride-1
// convolution is a plain GEMM (ops/gemm.h). Every output value is written once with a fixed
// summation order: no float atomics anywhere, reruns are bit-identical.
#pragma once

#include "ops/gemm.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/pair_list.h"
#include "ops/sparse/sparse_tensor.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>

namespace lightloc::ops::sparse {

struct SparseConvSpec {
  uint32_t in_channels = 0;
  uint32_t out_channels = 0;
  int32_t kernel_size = 3;  // 1 or 3
  int32_t stride = 1;       // 1 or 2
  uint32_t volume() const { return uint32_t(kernel_size * kernel_size * kernel_size); }
};

// How a 3x3x3 (or strided) layer's forward and input gradient run: over the map's rows (output-
// stationary, shaders/sparse_conv*.comp: a tile computes every offset any of its rows uses) or over
// its pair list (one dispatch per offset, shaders/sparse_conv_pairs.comp: only pairs that exist).
// Auto: pairs where the device runs the subgroup family (measured faster on lavapipe), else rows.
enum class SparseConvAlgorithm { Auto, Rows, Pairs };

struct SparseConvOptions {
  uint32_t tile_rows = 0;          // output rows (pairs) per workgroup of the implicit GEMM; 0: device default
  uint64_t max_binding_bytes = 0;  // 0: device limits; smaller values force chunking (tests)
  uint32_t wgrad_splits = 0;       // row ranges of the weight gradient; 0: chosen for the device
  uint32_t wgrad_channels = 0;     // input channels per weight-gradient workgroup (4, 8, 16, 32); 0: auto
  bool natural_order = false;      // process rows in map order instead of mask order (tests)
  // Kernel family of the convolution (the weight gradient has one kernel): Auto follows the
  // device (rt::kernelProfile); Tiled is shaders/sparse_conv_tiled.comp with `tile` ({}: the device's).
  rt::KernelFamily kernel = rt::KernelFamily::Auto;
  rt::SparseConvTile tile{};
  SparseConvAlgorithm algorithm = SparseConvAlgorithm::Auto;
};

// Records out = [out +] [bias +] sum_k in[nbr[o][k']] W[k] [ReLU] (epilogue order as in gemm), where
// k' = k, or K-1-k when `mirror` (the transpose of a stride-1 map). nbr is out.rows() x K with
// global rows of `in` or -1; weights are (K in.cols()) x out.cols(). With `order` (a TiledTable's),
// row p of nbr belongs to output row order[p]; the output is then bound whole.
void implicitGemmConv(rt::Stream& stream, const Tensor& nbr, bool mirror, const Tensor& in, const Tensor& weights,
                      Tensor& out, const GemmEpilogue& epilogue = {}, const SparseConvOptions& options = {},
                      const Tensor* order = nullptr);

// Records out = [out +] sum over offsets k, pairs (i, o) of offset k of in[i] W[k], then [+ bias]
// [ReLU], one dispatch per offset (forward; in: the map's input rows, out: its output rows). With
// `transposed`, out[i] += in[o] W[k] instead: the input gradient, given grad_out as `in` and the
// transposed weights (transposeKernelWeights). A row may be a pair's destination at most once per
// offset, which every kernel map of a coordinate map satisfies (it is injective per offset). Throws
// DeviceError where an operand exceeds one binding: check pairListFits first.
void pairListConv(rt::Stream& stream, const PairList& pairs, bool transposed, const Tensor& in, const Tensor& weights,
                  Tensor& out, const GemmEpilogue& epilogue = {}, const SparseConvOptions& options = {});

// Whether pairListConv can bind these operands whole (the pair list defined and every operand
// within one binding).
bool pairListFits(const PairList& pairs, const Tensor& in, const Tensor& weights, const Tensor& out,
                  const SparseConvOptions& options = {});

// Pairs per workgroup of pairListConv: options.tile_rows, else the device's.
uint32_t pairConvTileRows(const rt::Context& ctx, const SparseConvOptions& options);

// Records grad_weights = sum_o in[nbr[o][k]]^T grad_out[o] per offset k (overwrites), split over
// row ranges and reduced in a fixed order; `order` as in implicitGemmConv (grad_out bound whole).
void implicitGemmWeightGradient(rt::Stream& stream, const Tensor& nbr, const Tensor& in, const Tensor& grad_out,
                                Tensor& grad_weights, const SparseConvOptions& options = {},
                                const Tensor* order = nullptr);

// The same over a pair list of the map (ops/sparse/pair_list.h): only pairs that exist are read.
void implicitGemmWeightGradient(rt::Stream& stream, const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                                Tensor& grad_weights, const SparseConvOptions& options = {});

// Records grad_weights = sum over pairs (i, o) of offset k of in[i]^T grad_out[o] per offset k
// (overwrites) as one NN product per offset (shaders/sparse_conv_pairs_wgrad.comp). Throws
// DeviceError where an operand exceeds one binding: check pairListWeightGradientFits first.
void pairListWeightGradient(rt::Stream& stream, const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                            Tensor& grad_weights, const SparseConvOptions& options = {});

// Whether pairListWeightGradient can bind these operands whole.
bool pairListWeightGradientFits(const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                                const Tensor& grad_weights, const SparseConvOptions& options = {});

// Records Wt = the per-offset transpose of W: (K Cout) x Cin, Wt[k] = W[k]^T.
void transposeKernelWeights(rt::Stream& stream, const Tensor& weights, uint32_t volume, Tensor& transposed);

// One convolution layer forward: builds (or reuses) the kernel map, allocates and returns the
// output sparse tensor (the stream also keeps it alive until the submit); `bias` (1 x Cout) may
// be null; ReLU is fused when `relu`.
SparseTensor sparseConvForward(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                               const SparseConvSpec& spec, const Tensor& weights, const Tensor* bias, bool relu,
                               const SparseConvOptions& options = {});

struct SparseConvGradients {
  Tensor input;    // in.rows() x Cin (undefined when not asked for)
  Tensor weights;  // (K Cin) x Cout
  Tensor bias;     // 1 x Cout
};

// Gradients of a layer without activation given grad_out = dL/d(out) (out.rows() x Cout; apply the
// ReLU backward first when the forward fused one). Records only, except that a strided layer
// run over map rows (not its pair list) builds its transposed map (and submits the stream) on first use.
// Without `input_gradient` (a first layer, whose input is data) the input gradient is left
// undefined and costs nothing.
SparseConvGradients sparseConvBackward(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                                       const SparseConvSpec& spec, const Tensor& weights, const Tensor& grad_out,
                                       const SparseConvOptions& options = {}, bool input_gradient = true);

// A layer's input gradient alone, the way sparseConvBackward computes it (a new in.rows() x Cin
// tensor); a strided layer run over map rows builds its transposed map (and submits) on first use.
Tensor sparseConvInputGradient(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                               const SparseConvSpec& spec, const Tensor& weights, const Tensor& grad_out,
                               const SparseConvOptions& options = {});

// A layer's weight gradient alone, the way sparseConvBackward computes it (overwrites
// grad_weights, (K Cin) x Cout); benchmarks time it on its own.
void sparseConvWeightGradient(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                              const SparseConvSpec& spec, const Tensor& grad_out, Tensor& grad_weights,
                              const SparseConvOptions& options = {});

}  // namespace lightloc::ops::sparse
