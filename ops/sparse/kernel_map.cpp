// Neighbour tables: one invocation per table element does one hash lookup.
#include "ops/sparse/kernel_map.h"

#include "base/error.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <numeric>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `KernelMapParams` in shaders/sparse_kernel_map.comp.
struct KernelMapParams {
  uint32_t rows, ldn, kernel_size;
  int32_t step;
  uint32_t slot_mask, start_mask;
};
static_assert(sizeof(KernelMapParams) == 24, "must match shaders/sparse_kernel_map.comp");

// Mirrors `MaskParams` in shaders/sparse_neighbour_mask.comp.
struct MaskParams {
  uint32_t rows, ldn, volume, first;
};
static_assert(sizeof(MaskParams) == 16, "must match shaders/sparse_neighbour_mask.comp");

// Mirrors `PermuteParams` in shaders/sparse_permute_rows.comp.
struct PermuteParams {
  uint32_t rows, ld4;
};
static_assert(sizeof(PermuteParams) == 8, "must match shaders/sparse_permute_rows.comp");

}  // namespace

std::array<int32_t, 3> kernelOffset(int32_t kernel_size, int32_t k) {
  const int32_t s = kernel_size;
  const int32_t centre = s % 2 == 1 ? s / 2 : 0;
  return {k % s - centre, (k / s) % s - centre, k / (s * s) - centre};
}

Tensor buildNeighbourTable(rt::Stream& stream, const CoordinateMap& query, const CoordinateMap& table,
                           int32_t kernel_size, int32_t step, const std::string& name) {
  if (kernel_size < 1 || kernel_size > 3) {
    throw InputError(name + ": kernel size " + std::to_string(kernel_size) + " is not supported (1 or 3)");
  }
  rt::Context& ctx = stream.context();
  const uint64_t volume = uint64_t(kernel_size) * kernel_size * kernel_size;
  Tensor nbr(ctx, name, query.rows(), volume, DType::I32);
  if (query.rows() == 0) return nbr;
  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get({"sparse_kernel_map",
                                               {K::TexelUvec4, K::TexelUvec4, K::TexelUint, K::Storage},
                                               sizeof(KernelMapParams),
                                               {kWorkgroup}});
  // Rows per dispatch so that the table binding stays within the storage limit.
  const uint64_t row_bytes = nbr.stride() * 4;
  const uint64_t step_rows = std::max<uint64_t>(ctx.limits().max_storage_buffer_range / row_bytes, 1);
  for (uint64_t r0 = 0; r0 < query.rows(); r0 += step_rows) {
    const uint64_t rows = std::min(step_rows, query.rows() - r0);
    KernelMapParams params{static_cast<uint32_t>(rows),        static_cast<uint32_t>(nbr.stride()),
                           static_cast<uint32_t>(kernel_size), step,
                           table.table().slotMask(),           table.table().startMask()};
    const uint64_t elements = rows * nbr.stride();
    stream.dispatchLinear(
        p, {query.coordinates().rowView(r0, rows), table.table().keys(), table.table().values(), nbr.rowView(r0, rows)},
        &params, (elements + kWorkgroup - 1) / kWorkgroup, "sparse_kernel_map");
  }
  return nbr;
}

Tensor recordNeighbourMasks(rt::Stream& stream, const Tensor& nbr, const std::string& name) {
  const uint64_t rows = nbr.rows(), volume = nbr.cols();
  if (volume > 32) throw Error(name + ": " + std::to_string(volume) + " kernel offsets do not fit a 32-bit mask");
  if (rows == 0) return {};
  rt::Context& ctx = stream.context();
  Tensor masks(ctx, name + ".masks", 1, rows, DType::I32);
  using K = rt::BindingKind;
  const rt::Pipeline& p =
      ctx.pipelines().get({"sparse_neighbour_mask", {K::Storage, K::Storage}, sizeof(MaskParams), {kWorkgroup}});
  const uint64_t row_bytes = nbr.stride() * 4;
  const uint64_t step_rows = std::max<uint64_t>(ctx.limits().max_storage_buffer_range / row_bytes, 1);
  for (uint64_t r0 = 0; r0 < rows; r0 += step_rows) {
    const uint64_t count = std::min(step_rows, rows - r0);
    MaskParams params{static_cast<uint32_t>(count), static_cast<uint32_t>(nbr.stride()), static_cast<uint32_t>(volume),
                      static_cast<uint32_t>(r0)};
    stream.dispatchLinear(p, {nbr.rowView(r0, count), masks.view()}, &params, (count + kWorkgroup - 1) / kWorkgroup,
                          "sparse_neighbour_mask");
  }
  return masks;
}

namespace {

// The stable mask order of the rows (deterministic; unsigned, so that bit 31 sorts last).
std::vector<int32_t> maskOrder(std::span<const int32_t> masks) {
  std::vector<int32_t> order(masks.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) {
    return static_cast<uint32_t>(masks[a]) < static_cast<uint32_t>(masks[b]);
  });
  return order;
}

}  // namespace

bool tilesOnHost(const Tensor& nbr) {
  return nbr.view().buffer->mapped() != nullptr || nbr.bytes() > nbr.context().limits().max_storage_buffer_range;
}

TiledTable tileOnHost(const Tensor& nbr, const std::string& name) {
  const uint64_t rows = nbr.rows(), volume = nbr.cols();
  const std::vector<int32_t> table = nbr.downloadInts();
  std::vector<int32_t> masks(rows, 0);
  for (uint64_t r = 0; r < rows; ++r) {
    uint32_t m = 0;
    for (uint64_t k = 0; k < volume; ++k) m |= uint32_t(table[r * volume + k] >= 0) << k;
    masks[r] = static_cast<int32_t>(m);
  }
  const std::vector<int32_t> order = maskOrder(masks);
  std::vector<int32_t> sorted(rows * volume);
  for (uint64_t q = 0; q < rows; ++q) std::copy_n(&table[uint64_t(order[q]) * volume], volume, &sorted[q * volume]);
  rt::Context& ctx = nbr.context();
  TiledTable t{Tensor(ctx, name + ".order", rows, 1, DType::I32),
               Tensor(ctx, name + ".tiled", rows, volume, DType::I32)};
  t.order.uploadInts(order);
  t.nbr.uploadInts(sorted);
  return t;
}

TiledTable tileByMasks(rt::Stream& stream, const Tensor& nbr, std::span<const int32_t> masks, const std::string& name) {
  const uint64_t rows = nbr.rows(), volume = nbr.cols();
  if (masks.size() != rows) {
    throw Error(name + ": " + std::to_string(masks.size()) + " masks for " + std::to_string(rows) + " rows");
  }
  const std::vector<int32_t> order = maskOrder(masks);
  rt::Context& ctx = nbr.context();
  TiledTable t{Tensor(ctx, name + ".order", rows, 1, DType::I32),
               Tensor(ctx, name + ".tiled", rows, volume, DType::I32)};
  t.order.uploadInts(order);
  if (rows == 0) return t;
  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get(
      {"sparse_permute_rows", {K::Storage, K::Storage, K::Storage}, sizeof(PermuteParams), {kWorkgroup}});
  PermuteParams params{static_cast<uint32_t>(rows), static_cast<uint32_t>(nbr.stride() / 4)};
  const uint64_t texels = rows * params.ld4;
  stream.dispatchLinear(p, {nbr.view(), t.order.view(), t.nbr.view()}, &params, (texels + kWorkgroup - 1) / kWorkgroup,
                        "sparse_permute_rows");
  return t;
}

TiledTable tileByNeighbourMask(rt::Stream& stream, const Tensor& nbr, const std::string& name) {
  if (tilesOnHost(nbr)) {
    stream.submitAndWait();
    return tileOnHost(nbr, name);
  }
  const Tensor masks = recordNeighbourMasks(stream, nbr, name);
  stream.submitAndWait();
  const std::vector<int32_t> host = masks.defined() ? masks.downloadInts() : std::vector<int32_t>{};
  return tileByMasks(stream, nbr, host, name);
}

}  // namespace lightloc::ops::sparse
