// Launcher of shaders/sparse_conv_wgrad.comp: the sparse convolution's weight gradient over the
// kernel map's rows or a pair list, split into slabs summed in a fixed order (shaders/sparse_sum_slabs.comp).
#include "ops/sparse/sparse_conv.h"

#include "ops/sparse/sparse_conv_limits.h"
#include "ops/workgroup.h"

#include <algorithm>
#include <string>

namespace lightloc::ops::sparse {

namespace {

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

// lavapipe ends a shader's loops silently after 65,535 iterations: rounds per split at most.
constexpr uint64_t kMaxWgradRounds = 32768;

using K = rt::BindingKind;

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
  const SparseBindingLimits lim = sparseBindingLimits(ctx, options.max_binding_bytes);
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
  const uint64_t out_step = whole_out ? sparseRowsPerChunk(lim.texel, grad_out.stride() * 4, 1)
                                      : std::min(sparseRowsPerChunk(lim.texel, grad_out.stride() * 4, 1),
                                                 sparseRowsPerChunk(lim.texel32, source.nbr->stride() * 4, 1));
  if (source.order && out_step < grad_out.rows()) {
    throw DeviceError(std::string(op) + ": '" + grad_out.name() + "' exceeds one texel binding in mask order");
  }
  const uint64_t in_step = sparseRowsPerChunk(lim.texel, in.stride() * 4, 1);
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
  if (splits > 1) recordSlabSum(stream, target, splits, grad_weights);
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

void recordSlabSum(rt::Stream& stream, const Tensor& slabs, uint64_t splits, Tensor& out) {
  const rt::Pipeline& sum = out.context().pipelines().get(
      {"sparse_sum_slabs", {K::TexelVec4, K::Storage}, sizeof(SumSlabsParams), {kWorkgroup}});
  SumSlabsParams params{static_cast<uint32_t>(out.bytes() / 16), static_cast<uint32_t>(splits)};
  stream.dispatchLinear(sum, {slabs.view(), out.view()}, &params, (params.count4 + kWorkgroup - 1) / kWorkgroup,
                        "sparse_sum_slabs");
}

void implicitGemmWeightGradient(rt::Stream& stream, const Tensor& nbr, const Tensor& in, const Tensor& grad_out,
                                Tensor& grad_weights, const SparseConvOptions& options, const Tensor* order) {
  const char* op = "sparse conv weight gradient";
  checkWeightGradient(op, in, grad_out, grad_weights);
  const uint32_t volume = static_cast<uint32_t>(grad_weights.rows() / in.cols());
  checkKernelMap(op, nbr, grad_out.rows(), volume);
  if (order) checkKernelMap(op, *order, grad_out.rows(), 1);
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
  if (pairs.pairs.bytes() > sparseBindingLimits(grad_weights.context(), 0).texel32) {
    throw DeviceError(std::string(op) + ": '" + pairs.pairs.name() + "' exceeds one texel binding");
  }
  recordWeightGradient(stream, {nullptr, nullptr, &pairs}, volume, in, grad_out, grad_weights, options);
}

}  // namespace lightloc::ops::sparse
