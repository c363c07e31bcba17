// Neighbour tables: one invocation per table element does one hash lookup.
#include "ops/sparse/kernel_map.h"

#include "runtime/context.h"
#include "runtime/error.h"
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

constexpr uint32_t kWorkgroup = 64;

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
                                               sizeof(KernelMapParams), {kWorkgroup}});
  // Rows per dispatch so that the table binding stays within the storage limit.
  const uint64_t row_bytes = nbr.stride() * 4;
  const uint64_t step_rows = std::max<uint64_t>(ctx.limits().max_storage_buffer_range / row_bytes, 1);
  for (uint64_t r0 = 0; r0 < query.rows(); r0 += step_rows) {
    const uint64_t rows = std::min(step_rows, query.rows() - r0);
    KernelMapParams params{static_cast<uint32_t>(rows), static_cast<uint32_t>(nbr.stride()),
                           static_cast<uint32_t>(kernel_size), step, table.table().slotMask(),
                           table.table().startMask()};
    const uint64_t elements = rows * nbr.stride();
    stream.dispatchLinear(p, {query.coordinates().rowView(r0, rows), table.table().keys(), table.table().values(),
                              nbr.rowView(r0, rows)},
                          &params, (elements + kWorkgroup - 1) / kWorkgroup, "sparse_kernel_map");
  }
  return nbr;
}

TiledTable tileByNeighbourMask(rt::Stream& stream, const Tensor& nbr, const std::string& name) {
  stream.submitAndWait();
  const uint64_t rows = nbr.rows(), volume = nbr.cols();
  const std::vector<int32_t> table = nbr.downloadInts();
  std::vector<uint64_t> mask(rows, 0);  // K <= 27 < 64 bits
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t k = 0; k < volume; ++k) mask[r] |= uint64_t(table[r * volume + k] >= 0) << k;
  }
  std::vector<int32_t> order(rows);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int32_t a, int32_t b) { return mask[a] < mask[b]; });
  std::vector<int32_t> sorted(rows * volume);
  for (uint64_t p = 0; p < rows; ++p) {
    std::copy_n(&table[uint64_t(order[p]) * volume], volume, &sorted[p * volume]);
  }
  TiledTable t{Tensor(nbr.context(), name + ".order", rows, 1, DType::I32),
               Tensor(nbr.context(), name + ".tiled", rows, volume, DType::I32)};
  t.order.uploadInts(order);
  t.nbr.uploadInts(sorted);
  return t;
}

}  // namespace lightloc::ops::sparse
