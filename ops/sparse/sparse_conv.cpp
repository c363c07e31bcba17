// Launchers of shaders/sparse_conv.comp (implicit GEMM), the weight transpose and the layer-level
// forward/backward (the weight gradient's launcher is sparse_conv_wgrad.cpp). Operands that may
// exceed one binding (input features, output rows, the map) are processed in chunks: output-row
// chunks x input-row windows, accumulated in a fixed order.
#include "ops/sparse/sparse_conv.h"

#include "base/error.h"
#include "ops/reduce.h"
#include "ops/shape_check.h"
#include "ops/sparse/sparse_conv_limits.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <memory>
#include <vector>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `SparseConvParams` in shaders/sparse_conv.comp.
struct SparseConvParams {
  uint32_t m, n, cin, lda, ldb, ldc, ldn, kvol, in_first, in_count, flags;
};
static_assert(sizeof(SparseConvParams) == 44, "must match shaders/sparse_conv.comp");

// Mirrors `TransposeParams` in shaders/sparse_transpose_weights.comp.
struct TransposeParams {
  uint32_t kernel_volume, cin, cout, ldw, ldt;
};
static_assert(sizeof(TransposeParams) == 20, "must match shaders/sparse_transpose_weights.comp");

constexpr uint32_t kFlagBias = 1, kFlagRelu = 2, kFlagAccumulate = 4, kFlagMirror = 8, kFlagOrdered = 16;

// Input channels from which Auto runs a layer's forward over its pair list (usablePairs).
constexpr uint64_t kPairsMinForwardChannels = 64;
// Input channels from which Auto runs a layer's weight gradient over its pair list as NN products.
constexpr uint64_t kPairsMinWgradChannels = 32;

using K = rt::BindingKind;

uint32_t convTileRows(const rt::Context& ctx, const SparseConvOptions& options) {
  if (options.tile_rows) return options.tile_rows;
  // Measured on lavapipe at subgroup size 8 (LightLoc-like frames, mask-ordered rows): 24-32 rows
  // amortize the weight fetches best; wider subgroups keep one row per lane.
  const uint32_t sg = ctx.limits().subgroup_size;
  return sg <= 8 ? 32 : sg;
}

// The convolution kernel of a call: shader, specialization constants, output rows and vec4
// columns per workgroup.
struct ConvKernel {
  const char* shader;
  std::vector<uint32_t> spec;
  uint32_t rows, cols4;
};

ConvKernel convKernel(const rt::Context& ctx, const SparseConvOptions& options, uint64_t cout, const Tensor& out) {
  if (rt::resolveKernelFamily(ctx, options.kernel) != rt::KernelFamily::Tiled) {
    const uint32_t sg = ctx.limits().subgroup_size;
    const uint32_t tm = convTileRows(ctx, options);
    return {"sparse_conv", {sg, tm}, tm, sg};
  }
  rt::SparseConvTile t = options.tile.rows ? options.tile : rt::kernelProfile(ctx).sparse;
  if (!t.rows || !t.cols4 || !t.chunk4 || !t.rows_per_thread || t.rows % t.rows_per_thread != 0) {
    throw Error("sparse conv (tiled): " + std::to_string(t.rows) + " rows, " + std::to_string(t.cols4) +
                " vec4 columns, " + std::to_string(t.rows_per_thread) + " rows per thread is not a valid tile");
  }
  // Narrow outputs (3 or 32 channels) take a narrower tile rather than idle threads.
  const uint64_t n4 = (cout + 3) / 4;
  while (t.cols4 > 1 && t.cols4 / 2 >= n4) t.cols4 /= 2;
  const uint64_t shared = uint64_t(t.rows) * 4 + uint64_t(t.rows) * t.chunk4 * 16 + 4ull * t.chunk4 * t.cols4 * 16;
  if (t.threads() > ctx.limits().max_workgroup_invocations || shared > ctx.limits().max_shared_memory) {
    throw DeviceError("sparse conv (tiled) into '" + out.name() + "': a tile of " + std::to_string(t.threads()) +
                      " threads and " + std::to_string(shared) + " bytes of shared memory exceeds the device (" +
                      std::to_string(ctx.limits().max_workgroup_invocations) + " invocations, " +
                      std::to_string(ctx.limits().max_shared_memory) + " bytes)");
  }
  return {"sparse_conv_tiled", {t.threads(), t.rows, t.cols4, t.rows_per_thread, t.chunk4}, t.rows, t.cols4};
}

}  // namespace

void implicitGemmConv(rt::Stream& stream, const Tensor& nbr, bool mirror, const Tensor& in, const Tensor& weights,
                      Tensor& out, const GemmEpilogue& epilogue, const SparseConvOptions& options,
                      const Tensor* order) {
  const char* op = "sparse conv";
  requireDefined(op, in, "input");
  requireDefined(op, weights, "weights");
  requireDefined(op, out, "output");
  const uint64_t cin = in.cols(), cout = out.cols();
  if (cin == 0 || weights.rows() % cin != 0 || weights.cols() != cout) {
    throw Error(std::string(op) + ": weights " + describe(weights) + " must be (K x " + std::to_string(cin) + ") x " +
                std::to_string(cout) + " for input " + describe(in) + " and output " + describe(out));
  }
  const uint32_t volume = static_cast<uint32_t>(weights.rows() / cin);
  checkKernelMap(op, nbr, out.rows(), volume);
  if (epilogue.bias && (epilogue.bias->rows() != 1 || epilogue.bias->cols() != cout)) {
    throw Error(std::string(op) + ": bias " + describe(*epilogue.bias) + " must be 1 x " + std::to_string(cout));
  }
  if (out.rows() == 0 || cout == 0) return;
  rt::Context& ctx = out.context();
  const SparseBindingLimits lim = sparseBindingLimits(ctx, options.max_binding_bytes);
  if (weights.bytes() > lim.texel) {
    throw DeviceError(std::string(op) + ": weights '" + weights.name() + "' exceed one texel binding");
  }
  const ConvKernel kernel = convKernel(ctx, options, cout, out);
  const uint32_t tm = kernel.rows;
  const rt::Pipeline& p =
      ctx.pipelines().get({kernel.shader,
                           {K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelInt, K::Storage, K::TexelInt},
                           sizeof(SparseConvParams),
                           kernel.spec});
  const Tensor& bias = epilogue.bias ? *epilogue.bias : weights;  // any valid binding when unused
  if (order) checkKernelMap(op, *order, out.rows(), 1);
  // Permuted rows scatter over the whole output, so the ordered path binds it whole.
  const uint64_t out_step = order ? out.rows()
                                  : std::min(sparseRowsPerChunk(std::min(lim.storage, lim.texel), out.stride() * 4, tm),
                                             sparseRowsPerChunk(lim.texel32, nbr.stride() * 4, tm));
  const uint64_t in_step = sparseRowsPerChunk(lim.texel, in.stride() * 4, 1);
  const uint64_t in_rows = std::max<uint64_t>(in.rows(), 1);  // an empty input still binds (all -1)
  const uint64_t groups_x = ((cout + 3) / 4 + kernel.cols4 - 1) / kernel.cols4;
  for (uint64_t o0 = 0; o0 < out.rows(); o0 += out_step) {
    const uint64_t rows = std::min(out_step, out.rows() - o0);
    for (uint64_t i0 = 0; i0 < in_rows; i0 += in_step) {
      const uint64_t window = std::min(in_step, in_rows - i0);
      const bool first = i0 == 0, last = i0 + window >= in_rows;
      uint32_t flags = (mirror ? kFlagMirror : 0) | (order ? kFlagOrdered : 0);
      if (first && epilogue.bias) flags |= kFlagBias;
      if (!first || epilogue.accumulate) flags |= kFlagAccumulate;
      if (last && epilogue.relu) flags |= kFlagRelu;
      SparseConvParams params{static_cast<uint32_t>(rows),
                              static_cast<uint32_t>(cout),
                              static_cast<uint32_t>(cin),
                              static_cast<uint32_t>(in.stride()),
                              static_cast<uint32_t>(weights.stride()),
                              static_cast<uint32_t>(out.stride()),
                              static_cast<uint32_t>(nbr.stride()),
                              volume,
                              static_cast<uint32_t>(i0),
                              static_cast<uint32_t>(in.rows() ? window : 0),
                              flags};
      const rt::BufferView in_view = in.rows() ? in.rowView(i0, window) : in.view();
      const rt::BufferView order_view = order ? order->view() : nbr.rowView(o0, rows);
      stream.dispatch(p,
                      {in_view, weights.view(), bias.view(), nbr.rowView(o0, rows), out.rowView(o0, rows), order_view},
                      &params, groups_x, (rows + tm - 1) / tm, kernel.shader);
    }
  }
}

void transposeKernelWeights(rt::Stream& stream, const Tensor& weights, uint32_t volume, Tensor& transposed) {
  const char* op = "transposeKernelWeights";
  requireDefined(op, weights, "weights");
  if (volume == 0 || weights.rows() % volume != 0) {
    throw Error(std::string(op) + ": " + describe(weights) + " is not " + std::to_string(volume) + " stacked blocks");
  }
  const uint64_t cin = weights.rows() / volume, cout = weights.cols();
  if (transposed.rows() != volume * cout || transposed.cols() != cin) {
    throw Error(std::string(op) + ": " + describe(transposed) + " must be " + std::to_string(volume * cout) + " x " +
                std::to_string(cin));
  }
  if (transposed.rows() == 0 || cin == 0) return;
  rt::Context& ctx = weights.context();
  const rt::Pipeline& p = ctx.pipelines().get(
      {"sparse_transpose_weights", {K::TexelVec4, K::Storage}, sizeof(TransposeParams), {kWorkgroup}});
  TransposeParams params{volume, static_cast<uint32_t>(cin), static_cast<uint32_t>(cout),
                         static_cast<uint32_t>(weights.stride()), static_cast<uint32_t>(transposed.stride())};
  const uint64_t blocks = uint64_t(volume) * ((cin + 3) / 4) * ((cout + 3) / 4);
  stream.dispatchLinear(p, {weights.view(), transposed.view()}, &params, (blocks + kWorkgroup - 1) / kWorkgroup,
                        "sparse_transpose_weights");
}

namespace {

void checkLayer(const char* op, const SparseTensor& in, const SparseConvSpec& spec, const Tensor& weights) {
  if (!in.map) throw Error(std::string(op) + ": input sparse tensor has no coordinate map");
  requireDefined(op, in.features, "input features");
  if (in.features.rows() != in.rows() || in.features.cols() != spec.in_channels) {
    throw Error(std::string(op) + ": input features " + describe(in.features) + " must be " +
                std::to_string(in.rows()) + " x " + std::to_string(spec.in_channels));
  }
  if (weights.rows() != uint64_t(spec.volume()) * spec.in_channels || weights.cols() != spec.out_channels) {
    throw Error(std::string(op) + ": weights " + describe(weights) + " must be " +
                std::to_string(spec.volume() * spec.in_channels) + " x " + std::to_string(spec.out_channels));
  }
}

bool isPlainGemm(const SparseConvSpec& spec) { return spec.kernel_size == 1 && spec.stride == 1; }

// A 1x1 stride-1 layer's GEMMs run in the kernel family the layer was asked for.
GemmOptions plainGemmOptions(const SparseConvOptions& o) {
  GemmOptions g;
  g.kernel = o.kernel;
  return g;
}

// The mask-ordered table when the kernels may use it (they bind `whole` in one piece), else null.
const TiledTable* usableTiled(const TiledTable& t, const Tensor& whole, const SparseConvOptions& o) {
  if (o.natural_order || !t.defined()) return nullptr;
  const SparseBindingLimits lim = sparseBindingLimits(whole.context(), o.max_binding_bytes);
  if (whole.bytes() > std::min(lim.storage, lim.texel) || t.nbr.bytes() > lim.texel32) return nullptr;
  return &t;
}

// Runs the implicit GEMM on the mask-ordered table when usable, else on `nbr` in map order.
void convolveWith(rt::Stream& stream, const Tensor& nbr, const TiledTable& tiled, bool mirror, const Tensor& in,
                  const Tensor& weights, Tensor& out, const GemmEpilogue& epilogue, const SparseConvOptions& o) {
  if (const TiledTable* t = usableTiled(tiled, out, o)) {
    implicitGemmConv(stream, t->nbr, mirror, in, weights, out, epilogue, o, &t->order);
  } else {
    implicitGemmConv(stream, nbr, mirror, in, weights, out, epilogue, o);
  }
}

// Whether a product runs over the pair list (SparseConvAlgorithm); `narrow`: one with too few
// input channels for it, where Auto keeps the map's rows.
bool usesPairs(const rt::Context& ctx, const SparseConvOptions& o, bool narrow) {
  if (o.natural_order || o.algorithm == SparseConvAlgorithm::Rows) return false;
  if (o.algorithm == SparseConvAlgorithm::Pairs) return true;
  return rt::resolveKernelFamily(ctx, o.kernel) == rt::KernelFamily::Subgroup && !narrow;
}

// The map's pair list when this layer runs over it, else null.
const PairList* usablePairs(rt::Stream& stream, CoordinateManager& manager, const KernelMap& km, const Tensor& in,
                            const Tensor& weights, const Tensor& out, const SparseConvOptions& o, bool forward) {
  // Measured on lavapipe (docs/architecture.md): a forward over pairs rewrites its output rows once
  // per offset, which costs more than it saves below 64 input channels (conv1, conv2); the input
  // gradient over pairs needs no transposed map and was faster at every width.
  if (!usesPairs(manager.context(), o, forward && in.cols() < kPairsMinForwardChannels)) return nullptr;
  const PairList& pairs = manager.pairList(stream, km);
  return pairListFits(pairs, in, weights, out, o) ? &pairs : nullptr;
}

// Throws Error unless grad_out is (the layer's output rows) x Cout.
void checkOutputGradient(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                         const SparseConvSpec& spec, const Tensor& grad_out) {
  requireDefined("sparseConvBackward", grad_out, "output gradient");
  const uint64_t out_rows =
      isPlainGemm(spec) ? in.rows() : manager.kernelMap(stream, in.map, spec.kernel_size, spec.stride).out->rows();
  if (grad_out.rows() != out_rows || grad_out.cols() != spec.out_channels) {
    throw Error("sparseConvBackward: output gradient " + describe(grad_out) + " must be " + std::to_string(out_rows) +
                " x " + std::to_string(spec.out_channels));
  }
}

}  // namespace

SparseTensor sparseConvForward(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                               const SparseConvSpec& spec, const Tensor& weights, const Tensor* bias, bool relu,
                               const SparseConvOptions& options) {
  checkLayer("sparseConvForward", in, spec, weights);
  rt::Context& ctx = manager.context();
  GemmEpilogue epilogue;
  epilogue.bias = bias;
  epilogue.relu = relu;
  if (isPlainGemm(spec)) {
    Tensor out(ctx, "sparse conv 1x1 output", in.rows(), spec.out_channels);
    gemm(stream, Transpose::NN, in.features, weights, out, epilogue, plainGemmOptions(options));
    return {in.map, std::move(out)};
  }
  const KernelMap& km = manager.kernelMap(stream, in.map, spec.kernel_size, spec.stride);
  Tensor out(ctx, "sparse conv output", km.out->rows(), spec.out_channels);
  if (const PairList* pairs = usablePairs(stream, manager, km, in.features, weights, out, options, true)) {
    pairListConv(stream, *pairs, false, in.features, weights, out, epilogue, options);
  } else {
    convolveWith(stream, km.nbr, km.tiled, false, in.features, weights, out, epilogue, options);
  }
  return {km.out, std::move(out)};
}

SparseConvGradients sparseConvBackward(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                                       const SparseConvSpec& spec, const Tensor& weights, const Tensor& grad_out,
                                       const SparseConvOptions& options, bool input_gradient) {
  checkLayer("sparseConvBackward", in, spec, weights);
  checkOutputGradient(stream, manager, in, spec, grad_out);
  rt::Context& ctx = manager.context();
  SparseConvGradients g{Tensor(), Tensor(ctx, "sparse conv weight gradient", weights.rows(), spec.out_channels),
                        Tensor(ctx, "sparse conv bias gradient", 1, spec.out_channels)};
  sumColumns(stream, grad_out, g.bias);
  sparseConvWeightGradient(stream, manager, in, spec, grad_out, g.weights, options);
  if (input_gradient) g.input = sparseConvInputGradient(stream, manager, in, spec, weights, grad_out, options);
  return g;
}

Tensor sparseConvInputGradient(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                               const SparseConvSpec& spec, const Tensor& weights, const Tensor& grad_out,
                               const SparseConvOptions& options) {
  checkLayer("sparseConvInputGradient", in, spec, weights);
  checkOutputGradient(stream, manager, in, spec, grad_out);
  rt::Context& ctx = manager.context();
  Tensor input(ctx, "sparse conv input gradient", in.rows(), spec.in_channels);
  if (isPlainGemm(spec)) {
    gemm(stream, Transpose::NT, grad_out, weights, input, {}, plainGemmOptions(options));
    return input;
  }
  const KernelMap& km = manager.kernelMap(stream, in.map, spec.kernel_size, spec.stride);
  Tensor wt(ctx, "sparse conv transposed weights", uint64_t(spec.volume()) * spec.out_channels, spec.in_channels);
  transposeKernelWeights(stream, weights, spec.volume(), wt);
  if (const PairList* pairs = usablePairs(stream, manager, km, grad_out, wt, input, options, false)) {
    pairListConv(stream, *pairs, true, grad_out, wt, input, {}, options);
  } else if (spec.stride != 1) {
    // The transposed map is built (the stream submitted) only here: the pair list needs none.
    const Tensor& transposed = manager.transposed(stream, km);
    convolveWith(stream, transposed, km.tiled_transposed, false, grad_out, wt, input, {}, options);
  } else {
    convolveWith(stream, km.nbr, km.tiled, true, grad_out, wt, input, {}, options);
  }
  return input;
}

void sparseConvWeightGradient(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                              const SparseConvSpec& spec, const Tensor& grad_out, Tensor& grad_weights,
                              const SparseConvOptions& options) {
  if (!in.map) throw Error("sparseConvWeightGradient: input sparse tensor has no coordinate map");
  checkOutputGradient(stream, manager, in, spec, grad_out);
  if (isPlainGemm(spec)) {
    gemm(stream, Transpose::TN, in.features, grad_out, grad_weights, {}, plainGemmOptions(options));
    return;
  }
  const KernelMap& km = manager.kernelMap(stream, in.map, spec.kernel_size, spec.stride);
  // Over the pair list where the map has one that fits a binding (only the pairs that exist): as
  // NN products per offset on the subgroup family, else the TN kernel; without a list, over map rows.
  const PairList& pairs = options.natural_order ? PairList{} : manager.pairList(stream, km);
  // Measured on lavapipe: over pairs from 32 input channels on (NN tiles of 32 channels would
  // compute 3 of 32 rows for conv1's 3).
  if (usesPairs(manager.context(), options, in.features.cols() < kPairsMinWgradChannels) &&
      pairListWeightGradientFits(pairs, in.features, grad_out, grad_weights, options)) {
    pairListWeightGradient(stream, pairs, in.features, grad_out, grad_weights, options);
  } else if (pairs.defined() && pairs.pairs.bytes() <= sparseBindingLimits(manager.context(), 0).texel32) {
    implicitGemmWeightGradient(stream, pairs, in.features, grad_out, grad_weights, options);
  } else {
    implicitGemmWeightGradient(stream, km.nbr, in.features, grad_out, grad_weights, options);
  }
}

}  // namespace lightloc::ops::sparse
