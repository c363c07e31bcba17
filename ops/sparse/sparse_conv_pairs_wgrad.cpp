// Launcher of shaders/sparse_conv_pairs_wgrad.comp: the sparse convolution's weight gradient over a
// pair list as one NN product per offset, split into slabs summed in a fixed order where an
// offset's pairs would outrun lavapipe's loop limit.
#include "ops/sparse/sparse_conv.h"

#include "base/error.h"
#include "ops/shape_check.h"
#include "ops/sparse/sparse_conv_limits.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <string>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `PairWgradParams` in shaders/sparse_conv_pairs_wgrad.comp.
struct PairWgradParams {
  uint32_t cin, cout, lda, ldb, ldc, volume, splits, per_split;
};
static_assert(sizeof(PairWgradParams) == 32, "must match shaders/sparse_conv_pairs_wgrad.comp");

// lavapipe ends a shader's loops silently after 65,535 iterations; a split takes 4 pairs a step.
constexpr uint64_t kMaxPairsPerSplit = 4 * 32768;

using K = rt::BindingKind;

}  // namespace

bool pairListWeightGradientFits(const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                                const Tensor& grad_weights, const SparseConvOptions& options) {
  if (!pairs.defined()) return false;
  const SparseBindingLimits lim = sparseBindingLimits(grad_weights.context(), options.max_binding_bytes);
  const uint64_t splits = std::max<uint64_t>((grad_out.rows() + kMaxPairsPerSplit - 1) / kMaxPairsPerSplit, 1);
  return in.bytes() <= lim.texel32 && grad_out.bytes() <= lim.texel && pairs.pairs.bytes() <= lim.texel32 &&
         pairs.offsets.bytes() <= lim.texel32 && splits * grad_weights.bytes() <= lim.storage;
}

void pairListWeightGradient(rt::Stream& stream, const PairList& pairs, const Tensor& in, const Tensor& grad_out,
                            Tensor& grad_weights, const SparseConvOptions& options) {
  const char* op = "sparse conv weight gradient (pair list, NN)";
  requireDefined(op, in, "input");
  requireDefined(op, grad_out, "output gradient");
  requireDefined(op, grad_weights, "weight gradient");
  const uint64_t cin = in.cols(), cout = grad_out.cols();
  if (!pairs.defined() || cin == 0 || grad_weights.rows() != uint64_t(pairs.volume) * cin ||
      grad_weights.cols() != cout) {
    throw Error(std::string(op) + ": " + describe(grad_weights) + " must be (" + std::to_string(pairs.volume) + " x " +
                std::to_string(cin) + ") x " + std::to_string(cout) + " for a defined pair list");
  }
  if (grad_weights.rows() == 0 || cout == 0) return;
  if (!pairListWeightGradientFits(pairs, in, grad_out, grad_weights, options)) {
    throw DeviceError(std::string(op) + " into '" + grad_weights.name() +
                      "': an operand exceeds one binding of the device");
  }
  rt::Context& ctx = grad_weights.context();
  // An offset has at most one pair per output row.
  const uint64_t splits = std::max<uint64_t>((grad_out.rows() + kMaxPairsPerSplit - 1) / kMaxPairsPerSplit, 1);
  Tensor target = grad_weights;
  if (splits > 1) target = Tensor(ctx, grad_weights.name() + ".slabs", splits * grad_weights.rows(), cout);
  const uint32_t sg = ctx.limits().subgroup_size;
  const uint32_t tm = pairConvTileRows(ctx, options);
  const rt::Pipeline& p = ctx.pipelines().get({"sparse_conv_pairs_wgrad",
                                               {K::TexelFloat, K::TexelVec4, K::TexelIvec2, K::TexelInt, K::Storage},
                                               sizeof(PairWgradParams),
                                               {sg, tm}});
  PairWgradParams params{static_cast<uint32_t>(cin),
                         static_cast<uint32_t>(cout),
                         static_cast<uint32_t>(in.stride()),
                         static_cast<uint32_t>(grad_out.stride()),
                         static_cast<uint32_t>(target.stride()),
                         pairs.volume,
                         static_cast<uint32_t>(splits),
                         static_cast<uint32_t>(kMaxPairsPerSplit)};
  const uint64_t groups_x = ((cout + 3) / 4 + sg - 1) / sg;
  const uint64_t groups_y = splits * pairs.volume * ((cin + tm - 1) / tm);
  // Every slab row is written (zero where an offset has no pairs), so nothing needs clearing.
  stream.dispatch(p, {in.view(), grad_out.view(), pairs.pairs.view(), pairs.offsets.view(), target.view()}, &params,
                  groups_x, groups_y, "sparse_conv_pairs_wgrad");
  if (splits > 1) recordSlabSum(stream, target, splits, grad_weights);
}

}  // namespace lightloc::ops::sparse
