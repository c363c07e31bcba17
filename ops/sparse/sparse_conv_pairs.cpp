// Launcher of shaders/sparse_conv_pairs.comp: the sparse convolution over a kernel map's pair list,
// one dispatch per kernel offset, then one epilogue pass (bias, ReLU) over every output row.
#include "ops/sparse/sparse_conv.h"

#include "base/error.h"
#include "ops/shape_check.h"
#include "ops/sparse/sparse_conv_limits.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <string>
#include <vector>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `PairConvParams` in shaders/sparse_conv_pairs.comp.
struct PairConvParams {
  uint32_t n, cin, lda, ldb, ldc, offset;
};
static_assert(sizeof(PairConvParams) == 24, "must match shaders/sparse_conv_pairs.comp");

// Mirrors `PairArgsParams` in shaders/sparse_conv_pairs_args.comp.
struct PairArgsParams {
  uint32_t volume, tm, groups_x, max_y, stride;
};
static_assert(sizeof(PairArgsParams) == 20, "must match shaders/sparse_conv_pairs_args.comp");

// Mirrors `PairEpilogueParams` in shaders/sparse_conv_pairs_epilogue.comp.
struct PairEpilogueParams {
  uint32_t count4, ldc4, flags;
};
static_assert(sizeof(PairEpilogueParams) == 12, "must match shaders/sparse_conv_pairs_epilogue.comp");

constexpr uint32_t kPairFlagBias = 1, kPairFlagRelu = 2;

using K = rt::BindingKind;

}  // namespace

uint32_t pairConvTileRows(const rt::Context& ctx, const SparseConvOptions& options) {
  if (options.tile_rows) return options.tile_rows;
  // As the GEMM's NN kernel (ops/gemm.cpp, gemmTiles): two rows per lane up to 32 rows, which
  // measured fastest on lavapipe at 16 lanes (docs/architecture.md).
  const uint32_t sg = ctx.limits().subgroup_size;
  return std::max(sg, std::min(32u, 2 * sg));
}

bool pairListFits(const PairList& pairs, const Tensor& in, const Tensor& weights, const Tensor& out,
                  const SparseConvOptions& options) {
  if (!pairs.defined()) return false;
  const SparseBindingLimits lim = sparseBindingLimits(out.context(), options.max_binding_bytes);
  return in.bytes() <= lim.texel && weights.bytes() <= lim.texel && out.bytes() <= lim.storage &&
         pairs.pairs.bytes() <= lim.texel32 && pairs.offsets.bytes() <= lim.texel32;
}

void pairListConv(rt::Stream& stream, const PairList& pairs, bool transposed, const Tensor& in, const Tensor& weights,
                  Tensor& out, const GemmEpilogue& epilogue, const SparseConvOptions& options) {
  const char* op = "sparse conv (pair list)";
  requireDefined(op, in, "input");
  requireDefined(op, weights, "weights");
  requireDefined(op, out, "output");
  if (!pairs.defined()) throw Error(std::string(op) + ": the pair list is undefined (too large for one binding)");
  const uint64_t cin = in.cols(), cout = out.cols();
  if (cin == 0 || weights.rows() != uint64_t(pairs.volume) * cin || weights.cols() != cout) {
    throw Error(std::string(op) + ": weights " + describe(weights) + " must be (" + std::to_string(pairs.volume) +
                " x " + std::to_string(cin) + ") x " + std::to_string(cout) + " for input " + describe(in) +
                " and output " + describe(out));
  }
  if (epilogue.bias && (epilogue.bias->rows() != 1 || epilogue.bias->cols() != cout)) {
    throw Error(std::string(op) + ": bias " + describe(*epilogue.bias) + " must be 1 x " + std::to_string(cout));
  }
  if (out.rows() == 0 || cout == 0) return;
  rt::Context& ctx = out.context();
  if (!pairListFits(pairs, in, weights, out, options)) {
    throw DeviceError(std::string(op) + " into '" + out.name() + "': an operand exceeds one binding of the device");
  }
  if (!epilogue.accumulate) stream.fill(out.view(), 0u);
  // Each offset's dispatch is sized on the device from its pair count: exact grids (see
  // shaders/sparse_conv_pairs_args.comp) and no host round trip.
  const uint32_t sg = ctx.limits().subgroup_size;
  const uint32_t tm = pairConvTileRows(ctx, options);
  if (in.rows() > 0 && pairs.volume > 0) {
    const uint64_t groups_x = ((cout + 3) / 4 + sg - 1) / sg;
    Tensor args(ctx, out.name() + ".pair dispatch counts", pairs.volume, 3, DType::I32);
    PairArgsParams ap{pairs.volume, tm, static_cast<uint32_t>(groups_x), ctx.limits().max_workgroup_count[1],
                      static_cast<uint32_t>(args.stride())};
    const rt::Pipeline& a =
        ctx.pipelines().get({"sparse_conv_pairs_args", {K::Storage, K::Storage}, sizeof(PairArgsParams), {kWorkgroup}});
    stream.dispatchLinear(a, {pairs.offsets.view(), args.view()}, &ap, (pairs.volume + kWorkgroup - 1) / kWorkgroup,
                          "sparse_conv_pairs_args");
    const rt::Pipeline& p = ctx.pipelines().get({"sparse_conv_pairs",
                                                 {K::TexelVec4, K::TexelVec4, K::TexelInt, K::TexelInt, K::Storage},
                                                 sizeof(PairConvParams),
                                                 {sg, tm, transposed ? 1u : 0u}});
    const std::vector<rt::BufferView> bindings{in.view(), weights.view(), pairs.pairs.view(), pairs.offsets.view(),
                                               out.view()};
    for (uint32_t k = 0; k < pairs.volume; ++k) {
      PairConvParams params{static_cast<uint32_t>(cout),         static_cast<uint32_t>(cin),
                            static_cast<uint32_t>(in.stride()),  static_cast<uint32_t>(weights.stride()),
                            static_cast<uint32_t>(out.stride()), k};
      stream.dispatchIndirect(p, bindings, &params, args.rowView(k, 1),
                              transposed ? "sparse_conv_pairs transposed" : "sparse_conv_pairs");
    }
  }
  const uint32_t flags = (epilogue.bias ? kPairFlagBias : 0) | (epilogue.relu ? kPairFlagRelu : 0);
  if (flags == 0) return;
  const rt::Pipeline& e = ctx.pipelines().get(
      {"sparse_conv_pairs_epilogue", {K::TexelVec4, K::Storage}, sizeof(PairEpilogueParams), {kWorkgroup}});
  const uint64_t texels = out.bytes() / 16;
  PairEpilogueParams params{static_cast<uint32_t>(texels), static_cast<uint32_t>(out.stride() / 4), flags};
  const Tensor& bias = epilogue.bias ? *epilogue.bias : weights;  // any valid binding when unused
  stream.dispatchLinear(e, {bias.view(), out.view()}, &params, (texels + kWorkgroup - 1) / kWorkgroup,
                        "sparse_conv_pairs_epilogue");
}

}  // namespace lightloc::ops::sparse
