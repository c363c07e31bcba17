// Launcher of shaders/sparse_pair_list.comp: flags, their prefix sum, the scatter.
#include "ops/sparse/pair_list.h"

#include "base/error.h"
#include "ops/sparse/prefix_sum.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <limits>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `PairListParams` in shaders/sparse_pair_list.comp.
struct PairListParams {
  uint32_t rows, ldn, volume;
};
static_assert(sizeof(PairListParams) == 12, "must match shaders/sparse_pair_list.comp");

}  // namespace

PairList recordPairList(rt::Stream& stream, const Tensor& nbr, const std::string& name) {
  if (!nbr.defined() || nbr.dtype() != DType::I32) throw Error(name + ": the kernel map must be an int32 table");
  rt::Context& ctx = stream.context();
  const uint64_t rows = nbr.rows(), volume = nbr.cols(), entries = rows * volume;
  const uint64_t limit = ctx.limits().max_storage_buffer_range;
  // Every buffer is bound whole; a map too large for that keeps its own order (the caller's).
  if (entries > std::numeric_limits<uint32_t>::max() / 2 || nbr.bytes() > limit || 8 * entries > limit) return {};
  PairList list;
  list.volume = static_cast<uint32_t>(volume);
  list.pairs = Tensor(ctx, name + ".pairs", 1, std::max<uint64_t>(2 * entries, 1), DType::I32);
  list.offsets = Tensor(ctx, name + ".pair offsets", 1, volume + 1, DType::I32);
  if (entries == 0) {
    stream.fill(list.offsets.view(), 0u);
    return list;
  }
  Tensor flags(ctx, name + ".pair flags", 1, entries, DType::I32);
  Tensor positions(ctx, name + ".pair positions", 1, entries, DType::I32);
  Tensor total(ctx, name + ".pair count", 1, 1, DType::I32);
  using K = rt::BindingKind;
  PairListParams params{static_cast<uint32_t>(rows), static_cast<uint32_t>(nbr.stride()),
                        static_cast<uint32_t>(volume)};
  const uint64_t groups = (entries + kWorkgroup - 1) / kWorkgroup;
  const rt::Pipeline& flag_pass =
      ctx.pipelines().get({"sparse_pair_flags", {K::Storage, K::Storage}, sizeof(PairListParams), {kWorkgroup}});
  stream.dispatchLinear(flag_pass, {nbr.view(), flags.view()}, &params, groups, "sparse_pair_flags");
  exclusivePrefixSum(stream, flags.view(), entries, positions.view(), total.view());
  const rt::Pipeline& scatter =
      ctx.pipelines().get({"sparse_pair_scatter",
                           {K::Storage, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage},
                           sizeof(PairListParams),
                           {kWorkgroup}});
  stream.dispatchLinear(
      scatter, {nbr.view(), flags.view(), positions.view(), total.view(), list.pairs.view(), list.offsets.view()},
      &params, groups, "sparse_pair_scatter");
  return list;
}

std::vector<int32_t> referencePairList(const std::vector<int32_t>& nbr, uint64_t rows, uint32_t volume,
                                       std::vector<int32_t>* offsets) {
  std::vector<int32_t> pairs;
  offsets->assign(volume + 1, 0);
  for (uint32_t k = 0; k < volume; ++k) {
    (*offsets)[k] = static_cast<int32_t>(pairs.size() / 2);
    for (uint64_t o = 0; o < rows; ++o) {
      const int32_t i = nbr[o * volume + k];
      if (i < 0) continue;
      pairs.push_back(i);
      pairs.push_back(static_cast<int32_t>(o));
    }
  }
  (*offsets)[volume] = static_cast<int32_t>(pairs.size() / 2);
  return pairs;
}

}  // namespace lightloc::ops::sparse
