// Launchers of shaders/sparse_conv.comp (implicit GEMM), shaders/sparse_conv_wgrad.comp (weight
// gradient) and the layer-level forward/backward. Operands that may exceed one binding (input
// features, output rows, the map) are processed in chunks: output-row chunks x input-row windows,
// accumulated in a fixed order.
#include "ops/sparse/sparse_conv.h"

#include "base/error.h"
#include "ops/reduce.h"
#include "ops/shape_check.h"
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

// Mirrors `SparseWgradParams` in shaders/sparse_conv_wgrad.comp.
struct SparseWgradParams {
  uint32_t rows, cin, cout, lda, ldb, ldc, ldn, kvol, in_first, in_count, out_first, out_count, splits, slab_rows,
      accumulate, mode;
};
static_assert(sizeof(SparseWgradParams) == 64, "must match shaders/sparse_conv_wgrad.comp");

// Mirrors `SumSlabsParams` in shaders/sparse_sum_slabs.comp.
struct SumSlabsParams {
  uint32_t count4, slabs;
};

// Mirrors `TransposeParams` in shaders/sparse_transpose_weights.comp.
struct TransposeParams {
  uint32_t kernel_volume, cin, cout, ldw, ldt;
};
static_assert(sizeof(TransposeParams) == 20, "must match shaders/sparse_transpose_weights.comp");

constexpr uint32_t kFlagBias = 1, kFlagRelu = 2, kFlagAccumulate = 4, kFlagMirror = 8, kFlagOrdered = 16;
constexpr uint64_t kMaxWgradRounds = 32768;

using K = rt::BindingKind;

// Bytes one binding may span: a storage buffer, a vec4 texel binding (16-byte texels: features,
// weights) and a 32-bit texel binding (4-byte texels: kernel-map tables), each counted in its
// own element size.
struct Limits {
  uint64_t storage, texel, texel32;
};

Limits bindingLimits(const rt::Context& ctx, uint64_t override_bytes) {
  const uint64_t texels = ctx.limits().max_texel_buffer_elements;
  Limits l{ctx.limits().max_storage_buffer_range, texels * rt::texelBytes(K::TexelVec4),
           texels * rt::texelBytes(K::TexelInt)};
  if (override_bytes) {
    l.storage = std::min(l.storage, override_bytes);
    l.texel = std::min(l.texel, override_bytes);
    l.texel32 = std::min(l.texel32, override_bytes);
  }
  return l;
}

// Rows of `row_bytes` each that fit `limit` bytes, rounded down to a multiple of `multiple`.
uint64_t rowsPerChunk(uint64_t limit, uint64_t row_bytes, uint64_t multiple) {
  uint64_t rows = std::max<uint64_t>(limit / std::max<uint64_t>(row_bytes, 16), 1);
  if (rows >= multiple) rows = rows / multiple * multiple;
  return rows;
}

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

// Input channels per weight-gradient workgroup: the whole channel block up to 32, so that a round
// handles one map row and skips exactly the rows without the offset (a multiple of 4 dividing 4 SG).
uint32_t wgradChannels(uint64_t cin, uint32_t sg) {
  uint32_t best = 4;
  for (uint32_t t : {4u, 8u, 16u, 32u}) {
    if ((4 * sg) % t != 0) break;
    best = t;
    if (t >= cin) break;
  }
  return best;
}

void checkMap(const char* op, const Tensor& nbr, uint64_t rows, uint32_t volume) {
  requireDefined(op, nbr, "kernel map");
  if (nbr.dtype() != DType::I32 || nbr.rows() != rows || nbr.cols() != volume) {
    throw Error(std::string(op) + ": kernel map " + describe(nbr) + " must be an int32 " + std::to_string(rows) +
                " x " + std::to_string(volume) + " table");
  }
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
  checkMap(op, nbr, out.rows(), volume);
  if (epilogue.bias && (epilogue.bias->rows() != 1 || epilogue.bias->cols() != cout)) {
    throw Error(std::string(op) + ": bias " + describe(*epilogue.bias) + " must be 1 x " + std::to_string(cout));
  }
  if (out.rows() == 0 || cout == 0) return;
  rt::Context& ctx = out.context();
  const Limits lim = bindingLimits(ctx, options.max_binding_bytes);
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
  if (order) checkMap(op, *order, out.rows(), 1);
  // Permuted rows scatter over the whole output, so the ordered path binds it whole.
  const uint64_t out_step = order ? out.rows()
                                  : std::min(rowsPerChunk(std::min(lim.storage, lim.texel), out.stride() * 4, tm),
                                             rowsPerChunk(lim.texel32, nbr.stride() * 4, tm));
  const uint64_t in_step = rowsPerChunk(lim.texel, in.stride() * 4, 1);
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

namespace {

// Where the weight gradient's pairs come from: the map's rows (in map or mask order) or a pair list.
struct WgradSource {
  const Tensor* nbr = nullptr;    // the map (rows x K)
  const Tensor* order = nullptr;  // with the map: its rows' output rows
  const PairList* list = nullptr;
};

void recordWeightGradient(rt::Stream& stream, const WgradSource& source, uint32_t volume, const Tensor& in,
                          const Tensor& grad_out, Tensor& grad_weights, const SparseConvOptions& options) {
  const char* op = "sparse conv weight gradient";
  const uint64_t cin = in.cols(), cout = grad_out.cols();
  rt::Context& ctx = grad_weights.context();
  if (grad_out.rows() == 0 || in.rows() == 0) {
    stream.fill(grad_weights.view(), 0u);
    return;
  }
  const Limits lim = bindingLimits(ctx, options.max_binding_bytes);
  const uint32_t sg = ctx.limits().subgroup_size;
  const uint64_t groups_x = ((cout + 3) / 4 + sg - 1) / sg;
  const uint32_t tc = options.wgrad_channels ? options.wgrad_channels : wgradChannels(cin, sg);
  if (tc % 4 != 0 || (4 * sg) % tc != 0) {
    throw Error(std::string(op) + ": " + std::to_string(tc) +
                " channels per workgroup must be a multiple of 4 dividing " + std::to_string(4 * sg));
  }
  const uint64_t tiles_c = (cin + tc - 1) / tc;
  const uint64_t groups_per_split = uint64_t(volume) * tiles_c;
  // An offset has at most grad_out.rows() pairs (and a LiDAR map about 40 % of that).
  const uint64_t work_rows = grad_out.rows();
  uint64_t splits = options.wgrad_splits;
  if (splits == 0) {
    // Enough workgroups to fill the device; on lavapipe a few dozen keep both cores busy.
    const uint64_t wanted = ctx.isLavapipe() ? 32 : 4096;
    splits = std::clamp<uint64_t>((wanted + groups_x * groups_per_split - 1) / (groups_x * groups_per_split), 1,
                                  std::max<uint64_t>(work_rows / 512, 1));
  }
  // A workgroup reads SG pairs a round; lavapipe ends a shader's loops silently after 65,535
  // iterations in all, so a split takes at most kMaxWgradRounds rounds.
  const uint64_t min_splits = std::max<uint64_t>((work_rows + sg * kMaxWgradRounds - 1) / (sg * kMaxWgradRounds), 1);
  splits = std::max(splits, min_splits);
  const uint64_t slab_bytes = grad_weights.bytes();
  if (slab_bytes > lim.storage) {
    throw DeviceError(std::string(op) + ": '" + grad_weights.name() + "' exceeds one storage binding");
  }
  splits = std::min<uint64_t>(splits, std::max<uint64_t>(lim.storage / std::max<uint64_t>(slab_bytes, 16), 1));
  if (splits < min_splits) {
    throw DeviceError(std::string(op) + ": " + std::to_string(work_rows) + " rows of '" + grad_out.name() + "' need " +
                      std::to_string(min_splits) + " slabs of '" + grad_weights.name() +
                      "', more than one storage binding holds");
  }
  Tensor target = grad_weights;
  if (splits > 1) {
    target = Tensor(ctx, grad_weights.name() + ".slabs", splits * grad_weights.rows(), cout);
  }
  const rt::Pipeline& p = ctx.pipelines().get({"sparse_conv_wgrad",
                                               {K::TexelVec4, K::TexelVec4, K::TexelInt, K::Storage, K::TexelInt},
                                               sizeof(SparseWgradParams),
                                               {sg, tc}});
  // A map is chunked by output rows together with dY; a pair list binds whole and windows dY.
  const bool listed = source.list != nullptr;
  const bool whole_out = listed || source.order;
  const uint64_t out_step = whole_out ? rowsPerChunk(lim.texel, grad_out.stride() * 4, 1)
                                      : std::min(rowsPerChunk(lim.texel, grad_out.stride() * 4, 1),
                                                 rowsPerChunk(lim.texel32, source.nbr->stride() * 4, 1));
  if (source.order && out_step < grad_out.rows()) {
    throw DeviceError(std::string(op) + ": '" + grad_out.name() + "' exceeds one texel binding in mask order");
  }
  const uint64_t in_step = rowsPerChunk(lim.texel, in.stride() * 4, 1);
  const uint32_t mode = listed ? 2u : source.order ? 1u : 0u;
  bool first = true;
  for (uint64_t o0 = 0; o0 < grad_out.rows(); o0 += out_step) {
    const uint64_t rows = std::min(out_step, grad_out.rows() - o0);
    for (uint64_t i0 = 0; i0 < in.rows(); i0 += in_step) {
      const uint64_t window = std::min(in_step, in.rows() - i0);
      const uint64_t out_first = listed ? o0 : 0;
      SparseWgradParams params{static_cast<uint32_t>(rows),
                               static_cast<uint32_t>(cin),
                               static_cast<uint32_t>(cout),
                               static_cast<uint32_t>(in.stride()),
                               static_cast<uint32_t>(grad_out.stride()),
                               static_cast<uint32_t>(target.stride()),
                               static_cast<uint32_t>(listed ? 0 : source.nbr->stride()),
                               volume,
                               static_cast<uint32_t>(i0),
                               static_cast<uint32_t>(window),
                               static_cast<uint32_t>(out_first),
                               static_cast<uint32_t>(rows),
                               static_cast<uint32_t>(splits),
                               static_cast<uint32_t>(grad_weights.rows()),
                               first ? 0u : 1u,
                               mode};
      rt::BufferView table, aux;
      if (listed) {
        table = source.list->pairs.view();
        aux = source.list->offsets.view();
      } else {
        table = source.order ? source.nbr->view() : source.nbr->rowView(o0, rows);
        aux = source.order ? source.order->view() : table;
      }
      stream.dispatch(p, {in.rowView(i0, window), grad_out.rowView(o0, rows), table, target.view(), aux}, &params,
                      groups_x, splits * groups_per_split, "sparse_conv_wgrad");
      first = false;
    }
  }
  if (splits > 1) {
    const rt::Pipeline& sum =
        ctx.pipelines().get({"sparse_sum_slabs", {K::TexelVec4, K::Storage}, sizeof(SumSlabsParams), {kWorkgroup}});
    SumSlabsParams params{static_cast<uint32_t>(grad_weights.bytes() / 16), static_cast<uint32_t>(splits)};
    stream.dispatchLinear(sum, {target.view(), grad_weights.view()}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, "sparse_sum_slabs");
  }
}

void checkWeightGradient(const char* op, const Tensor& in, const Tensor& grad_out, const Tensor& grad_weights) {
  requireDefined(op, in, "input");
  requireDefined(op, grad_out, "output gradient");
  requireDefined(op, grad_weights, "weight gradient");
  const uint64_t cin = in.cols(), cout = grad_out.cols();
  if (cin == 0 || grad_weights.rows() % cin != 0 || grad_weights.cols() != cout) {
    throw Error(std::string(op) + ": " + describe(grad_weights) + " must be (K x " + std::to_string(cin) + ") x " +
                std::to_string(cout));
  }
}

}  // namespace

void implicitGemmWeightGradient(rt::Stream& stream, const Tensor& nbr, const Tensor& in, const Tensor& grad_out,
                                Tensor& grad_weights, const SparseConvOptions& options, const Tensor* order) {
  const char* op = "sparse conv weight gradient";
  checkWeightGradient(op, in, grad_out, grad_weights);
  const uint32_t volume = static_cast<uint32_t>(grad_weights.rows() / in.cols());
  checkMap(op, nbr, grad_out.rows(), volume);
  if (order) checkMap(op, *order, grad_out.rows(), 1);
  recordWeightGradient(stream, {&nbr, order, nullptr}, volume, in, grad_out, grad_weights, options);
}

void implicitGemmWeightGradient(rt::Stream& stream, const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                                Tensor& grad_weights, const SparseConvOptions& options) {
  const char* op = "sparse conv weight gradient (pair list)";
  checkWeightGradient(op, in, grad_out, grad_weights);
  const uint32_t volume = static_cast<uint32_t>(grad_weights.rows() / in.cols());
  if (!pairs.defined() || pairs.volume != volume) {
    throw Error(std::string(op) + ": the pair list has " + std::to_string(pairs.volume) + " offsets, the weights " +
                std::to_string(volume));
  }
  // The list binds whole (it is not chunked), so only the device's own limit applies to it.
  if (pairs.pairs.bytes() > bindingLimits(grad_weights.context(), 0).texel32) {
    throw DeviceError(std::string(op) + ": '" + pairs.pairs.name() + "' exceeds one texel binding");
  }
  recordWeightGradient(stream, {nullptr, nullptr, &pairs}, volume, in, grad_out, grad_weights, options);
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
      {"sparse_transpose_weights", {K::TexelFloat, K::Storage}, sizeof(TransposeParams), {kWorkgroup}});
  TransposeParams params{volume, static_cast<uint32_t>(cin), static_cast<uint32_t>(cout),
                         static_cast<uint32_t>(weights.stride()), static_cast<uint32_t>(transposed.stride())};
  const uint64_t texels = transposed.bytes() / 16;
  stream.dispatchLinear(p, {weights.view(), transposed.view()}, &params, (texels + kWorkgroup - 1) / kWorkgroup,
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
  const Limits lim = bindingLimits(whole.context(), o.max_binding_bytes);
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
  convolveWith(stream, km.nbr, km.tiled, false, in.features, weights, out, epilogue, options);
  return {km.out, std::move(out)};
}

SparseConvGradients sparseConvBackward(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in,
                                       const SparseConvSpec& spec, const Tensor& weights, const Tensor& grad_out,
                                       const SparseConvOptions& options) {
  checkLayer("sparseConvBackward", in, spec, weights);
  rt::Context& ctx = manager.context();
  const bool plain = isPlainGemm(spec);
  // Maps first: building a transposed map submits the stream, which ends earlier keep-alives.
  const KernelMap* km = plain ? nullptr : &manager.kernelMap(stream, in.map, spec.kernel_size, spec.stride);
  const Tensor* transposed = km && spec.stride != 1 ? &manager.transposed(stream, *km) : nullptr;
  const uint64_t out_rows = km ? km->out->rows() : in.rows();
  if (grad_out.rows() != out_rows || grad_out.cols() != spec.out_channels) {
    throw Error("sparseConvBackward: output gradient " + describe(grad_out) + " must be " + std::to_string(out_rows) +
                " x " + std::to_string(spec.out_channels));
  }
  SparseConvGradients g{Tensor(ctx, "sparse conv input gradient", in.rows(), spec.in_channels),
                        Tensor(ctx, "sparse conv weight gradient", weights.rows(), spec.out_channels),
                        Tensor(ctx, "sparse conv bias gradient", 1, spec.out_channels)};
  sumColumns(stream, grad_out, g.bias);
  if (plain) {
    gemm(stream, Transpose::NT, grad_out, weights, g.input, {}, plainGemmOptions(options));
    gemm(stream, Transpose::TN, in.features, grad_out, g.weights, {}, plainGemmOptions(options));
    return g;
  }
  Tensor wt(ctx, "sparse conv transposed weights", uint64_t(spec.volume()) * spec.out_channels, spec.in_channels);
  transposeKernelWeights(stream, weights, spec.volume(), wt);
  if (transposed) {
    convolveWith(stream, *transposed, km->tiled_transposed, false, grad_out, wt, g.input, {}, options);
  } else {
    convolveWith(stream, km->nbr, km->tiled, true, grad_out, wt, g.input, {}, options);
  }
  // Over the pair list where the map has one that fits a binding (only the pairs that exist),
  // else in map order.
  const PairList& pairs = options.natural_order ? PairList{} : manager.pairList(stream, *km);
  if (pairs.defined() && pairs.pairs.bytes() <= bindingLimits(ctx, 0).texel32) {
    implicitGemmWeightGradient(stream, pairs, in.features, grad_out, g.weights, options);
  } else {
    implicitGemmWeightGradient(stream, km->nbr, in.features, grad_out, g.weights, options);
  }
  return g;
}

}  // namespace lightloc::ops::sparse
