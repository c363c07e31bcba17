// Launchers of shaders/sparse_avg_pool.comp, sparse_global_pool.comp and sparse_gather.comp.
#include "ops/sparse/sparse_pooling.h"

#include "base/error.h"
#include "ops/shape_check.h"
#include "ops/sparse/kernel_map.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <memory>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `AvgPoolParams` in shaders/sparse_avg_pool.comp.
struct AvgPoolParams {
  uint32_t rows, stride4, kernel_size;
  int32_t step;
  uint32_t slot_mask, start_mask;
};
static_assert(sizeof(AvgPoolParams) == 24, "must match shaders/sparse_avg_pool.comp");

// Mirrors `GlobalPoolParams` in shaders/sparse_global_pool.comp.
struct GlobalPoolParams {
  uint32_t batches, stride4, cols;
};
static_assert(sizeof(GlobalPoolParams) == 12, "must match shaders/sparse_global_pool.comp");

// Mirrors `GatherParams` in shaders/sparse_gather.comp.
struct GatherParams {
  uint32_t rows, stride4, in_first, in_count, first_chunk;
};
static_assert(sizeof(GatherParams) == 20, "must match shaders/sparse_gather.comp");

using K = rt::BindingKind;

void requireFeatures(const char* op, const SparseTensor& t) {
  if (!t.map) throw Error(std::string(op) + ": sparse tensor has no coordinate map");
  requireDefined(op, t.features, "features");
  if (t.features.rows() != t.map->rows()) {
    throw Error(std::string(op) + ": features " + describe(t.features) + " do not match the " +
                std::to_string(t.map->rows()) + " coordinates");
  }
}

}  // namespace

SparseTensor averagePool(rt::Stream& stream, CoordinateManager& manager, const SparseTensor& in, int32_t factor) {
  requireFeatures("averagePool", in);
  if (factor < 2 || factor > 16)
    throw InputError("averagePool: kernel = stride = " + std::to_string(factor) + " must lie in [2, 16]");
  auto out_map = manager.strided(stream, in.map, factor);
  rt::Context& ctx = manager.context();
  Tensor out(ctx, "average pool output", out_map->rows(), in.channels());
  if (out.rows() == 0 || in.channels() == 0) return {out_map, std::move(out)};
  const rt::Pipeline& p = ctx.pipelines().get({"sparse_avg_pool",
                                               {K::TexelUvec4, K::TexelUvec4, K::TexelUint, K::TexelVec4, K::Storage},
                                               sizeof(AvgPoolParams),
                                               {kWorkgroup}});
  const HashTable& table = in.map->table();
  AvgPoolParams params{static_cast<uint32_t>(out.rows()),
                       static_cast<uint32_t>(out.stride() / 4),
                       static_cast<uint32_t>(factor),
                       in.tensorStride(),
                       table.slotMask(),
                       table.startMask()};
  const uint64_t texels = out.rows() * params.stride4;
  stream.dispatchLinear(p,
                        {out_map->coordinates().view(), table.keys(), table.values(), in.features.view(), out.view()},
                        &params, (texels + kWorkgroup - 1) / kWorkgroup, "sparse_avg_pool");
  return {out_map, std::move(out)};
}

Tensor globalPool(rt::Stream& stream, const SparseTensor& in, GlobalPoolMode mode) {
  requireFeatures("globalPool", in);
  const auto& offsets = in.map->batchOffsets();
  if (in.rows() > 0 && offsets.empty()) {
    throw Error("globalPool: the rows of the coordinate map are not grouped by batch index");
  }
  rt::Context& ctx = in.features.context();
  const uint32_t batches = in.map->batches();
  Tensor out(ctx, "global pool output", batches, in.channels());
  if (batches == 0 || in.channels() == 0) return out;
  Tensor offsets_tensor(ctx, "global pool offsets", 1, offsets.size(), DType::U32);
  std::vector<int32_t> host(offsets.begin(), offsets.end());
  offsets_tensor.uploadInts(host);
  const rt::Pipeline& p =
      ctx.pipelines().get({mode == GlobalPoolMode::Max ? "sparse_global_pool_max" : "sparse_global_pool_avg",
                           {K::TexelVec4, K::TexelUint, K::Storage},
                           sizeof(GlobalPoolParams),
                           {kWorkgroup}});
  GlobalPoolParams params{batches, static_cast<uint32_t>(out.stride() / 4), static_cast<uint32_t>(out.cols())};
  const uint64_t texels = uint64_t(batches) * params.stride4;
  stream.dispatchLinear(p, {in.features.view(), offsets_tensor.view(), out.view()}, &params,
                        (texels + kWorkgroup - 1) / kWorkgroup, "sparse_global_pool");
  return out;
}

Tensor rowsAtCoordinates(rt::Stream& stream, const CoordinateMap& table, const CoordinateMap& query) {
  return buildNeighbourTable(stream, query, table, 1, 1, "rows at coordinates");
}

Tensor gatherRowsAt(rt::Stream& stream, const Tensor& source, const Tensor& index, const std::string& name) {
  requireDefined("gatherRowsAt", source, "source");
  if (!index.defined() || index.dtype() != DType::I32 || index.cols() != 1) {
    throw Error("gatherRowsAt: index " + describe(index) + " must be a rows x 1 int32 tensor");
  }
  rt::Context& ctx = source.context();
  Tensor out(ctx, name, index.rows(), source.cols());
  if (out.rows() == 0 || out.cols() == 0) return out;
  const rt::Pipeline& p = ctx.pipelines().get(
      {"sparse_gather", {K::TexelVec4, K::TexelInt, K::Storage}, sizeof(GatherParams), {kWorkgroup}});
  const uint64_t row_bytes = source.stride() * 4;
  const uint64_t limit = std::min(ctx.limits().max_storage_buffer_range, ctx.limits().max_texel_buffer_elements * 16);
  if (out.bytes() > limit) throw DeviceError("gatherRowsAt: the output '" + name + "' exceeds one binding");
  const uint64_t in_rows = std::max<uint64_t>(source.rows(), 1);
  const uint64_t step = std::max<uint64_t>(limit / row_bytes, 1);
  for (uint64_t i0 = 0; i0 < in_rows; i0 += step) {
    const uint64_t window = std::min(step, in_rows - i0);
    GatherParams params{static_cast<uint32_t>(out.rows()), static_cast<uint32_t>(out.stride() / 4),
                        static_cast<uint32_t>(i0), static_cast<uint32_t>(source.rows() ? window : 0),
                        i0 == 0 ? 1u : 0u};
    const rt::BufferView in_view = source.rows() ? source.rowView(i0, window) : source.view();
    const uint64_t texels = out.rows() * params.stride4;
    stream.dispatchLinear(p, {in_view, index.view(), out.view()}, &params, (texels + kWorkgroup - 1) / kWorkgroup,
                          "sparse_gather");
  }
  return out;
}

Tensor featuresAtCoordinates(rt::Stream& stream, const SparseTensor& source, const CoordinateMap& query) {
  requireFeatures("featuresAtCoordinates", source);
  const Tensor index = rowsAtCoordinates(stream, *source.map, query);
  return gatherRowsAt(stream, source.features, index, "features at coordinates");
}

}  // namespace lightloc::ops::sparse
