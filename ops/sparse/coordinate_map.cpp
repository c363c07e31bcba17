// Coordinate-map builds: insert every source row's key (the smallest row wins each slot), flag
// the representatives, prefix-sum the flags into output rows (order of first occurrence), then
// scatter coordinates and turn slot values into output rows.
#include "ops/sparse/coordinate_map.h"

#include "ops/sparse/prefix_sum.h"
#include "runtime/context.h"
#include "runtime/error.h"
#include "runtime/pipeline.h"
#include "runtime/transfer.h"

#include <cmath>
#include <functional>
#include <numeric>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `InsertParams` in shaders/sparse_insert.comp.
struct InsertParams {
  uint32_t first_row, count, stride4, batch;
  float voxel_size;
  int32_t divisor;
  uint32_t slot_mask, start_mask;
};
static_assert(sizeof(InsertParams) == 32, "must match shaders/sparse_insert.comp");

// Mirrors `CompactParams` in shaders/sparse_compact.comp.
struct CompactParams {
  uint32_t count;
};
static_assert(sizeof(CompactParams) == 4, "must match shaders/sparse_compact.comp");

constexpr uint32_t kWorkgroup = 64;

using K = rt::BindingKind;

// Per-row scratch of one build, freed after the final submit.
struct Scratch {
  std::shared_ptr<rt::Buffer> slots, flags, rows, status, total;
  Scratch(rt::Context& ctx, uint64_t n, const std::string& what)
      : slots(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".slots")),
        flags(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".flags")),
        rows(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".rows")),
        status(std::make_shared<rt::Buffer>(ctx, 16, what + ".status")),
        total(std::make_shared<rt::Buffer>(ctx, 16, what + ".total")) {}
  static rt::BufferView whole(const std::shared_ptr<rt::Buffer>& b) { return {b, 0, b->size()}; }
};

using RecordInserts = std::function<void(const HashTable&, const Scratch&)>;

MapBuild build(rt::Stream& stream, uint64_t id, uint64_t n, int32_t out_stride, const HashTableOptions& options,
               const std::string& what, const std::string& row_kind, const RecordInserts& record_inserts) {
  rt::Context& ctx = stream.context();
  if (n > UINT32_MAX / 2) throw InputError(what + ": " + std::to_string(n) + " rows are too many for one map");
  const uint64_t row_bytes_limit = ctx.limits().max_storage_buffer_range / 16;  // coordinates: 16 bytes a row
  if (n > row_bytes_limit) {
    throw InputError(what + ": " + std::to_string(n) + " rows exceed one storage binding; split the batch");
  }
  HashTable table(ctx, what + ".hash", n, options);
  Scratch scratch(ctx, n, what);
  table.recordClear(stream);
  stream.fill({scratch.status, 0, 4}, 0u);
  stream.fill({scratch.status, 4, 4}, 0xFFFFFFFFu);
  const rt::BufferView total = Scratch::whole(scratch.total);
  stream.fill(total, 0u);
  if (n > 0) {
    record_inserts(table, scratch);
    auto& cache = ctx.pipelines();
    const rt::Pipeline& flags = cache.get({"sparse_flags", {K::Storage, K::Storage, K::Storage},
                                           sizeof(CompactParams), {kWorkgroup}});
    CompactParams params{static_cast<uint32_t>(n)};
    const uint64_t groups = (n + kWorkgroup - 1) / kWorkgroup;
    stream.dispatchLinear(flags, {Scratch::whole(scratch.slots), table.values(), Scratch::whole(scratch.flags)},
                          &params, groups, "sparse_flags");
    exclusivePrefixSum(stream, Scratch::whole(scratch.flags), n, Scratch::whole(scratch.rows), total);
  }
  stream.submitAndWait();

  uint32_t status[2] = {0, 0};
  rt::readBuffer(*scratch.status, 0, status, sizeof(status));
  uint32_t total_rows = 0;
  rt::readBuffer(*scratch.total, 0, &total_rows, sizeof(total_rows));
  if (status[0] & kStatusOutOfRange) {
    throw InputError(what + ": " + row_kind + " row " + std::to_string(status[1]) +
                     " has a coordinate outside the packable range (x, y, z in [" + std::to_string(kAxisMin) + ", " +
                     std::to_string(kAxisMax) + "] voxels, batch in [0, " + std::to_string(kBatchLimit - 1) +
                     "], finite)");
  }
  if (status[0] & kStatusTableFull) {
    throw Error(what + ": hash table with " + std::to_string(table.capacity()) + " slots is full at " + row_kind +
                " row " + std::to_string(status[1]));
  }
  const uint64_t out_rows = total_rows;
  Tensor coords(ctx, what + ".coordinates", out_rows, 4, DType::I32);
  Tensor source(ctx, what + ".source_rows", out_rows, 1, DType::I32);
  if (n > 0) {
    const rt::Pipeline& scatter = ctx.pipelines().get(
        {"sparse_scatter", {K::Storage, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage},
         sizeof(CompactParams), {kWorkgroup}});
    CompactParams params{static_cast<uint32_t>(n)};
    stream.dispatchLinear(scatter,
                          {Scratch::whole(scratch.slots), table.values(), Scratch::whole(scratch.flags),
                           Scratch::whole(scratch.rows), table.keys(), coords.view(), source.view()},
                          &params, (n + kWorkgroup - 1) / kWorkgroup, "sparse_scatter");
    stream.submitAndWait();
  }
  std::vector<int32_t> host = coords.downloadInts();
  auto map = std::make_shared<CoordinateMap>(id, out_stride, std::move(coords), std::move(table), std::move(host));
  return {std::move(map), std::move(source)};
}

InsertParams baseParams(const HashTable& table) {
  InsertParams p{};
  p.slot_mask = table.slotMask();
  p.start_mask = table.startMask();
  return p;
}

}  // namespace

CoordinateMap::CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                             std::vector<int32_t> host_coordinates)
    : id_(id),
      tensor_stride_(tensor_stride),
      coordinates_(std::move(coordinates)),
      table_(std::move(table)),
      host_(std::move(host_coordinates)) {
  const uint64_t n = coordinates_.rows();
  bool grouped = true;
  for (uint64_t r = 0; r < n; ++r) {
    const uint32_t b = static_cast<uint32_t>(host_[r * 4]);
    batches_ = std::max(batches_, b + 1);
    if (r > 0 && host_[r * 4] < host_[(r - 1) * 4]) grouped = false;
  }
  if (!grouped) return;
  batch_offsets_.assign(batches_ + 1, 0);
  for (uint64_t r = 0; r < n; ++r) ++batch_offsets_[static_cast<uint32_t>(host_[r * 4]) + 1];
  std::partial_sum(batch_offsets_.begin(), batch_offsets_.end(), batch_offsets_.begin());
}

MapBuild buildVoxelMap(rt::Stream& stream, uint64_t id, const Tensor& points, std::span<const uint64_t> frame_sizes,
                       float voxel_size, const HashTableOptions& options, const std::string& what) {
  if (!points.defined() || points.dtype() != DType::F32 || points.cols() < 3) {
    throw InputError(what + ": points must be an fp32 tensor with at least 3 columns (x, y, z)");
  }
  if (!(voxel_size > 0.0f) || !std::isfinite(voxel_size)) {
    throw InputError(what + ": voxel size " + std::to_string(voxel_size) + " must be positive and finite");
  }
  if (frame_sizes.size() >= kBatchLimit) {
    throw InputError(what + ": " + std::to_string(frame_sizes.size()) + " frames exceed the batch limit of " +
                     std::to_string(kBatchLimit - 1));
  }
  const uint64_t total = std::accumulate(frame_sizes.begin(), frame_sizes.end(), uint64_t{0});
  if (total != points.rows()) {
    throw InputError(what + ": frame sizes add up to " + std::to_string(total) + " points but the points tensor '" +
                     points.name() + "' has " + std::to_string(points.rows()) + " rows");
  }
  rt::Context& ctx = stream.context();
  const rt::Pipeline& insert = ctx.pipelines().get({"sparse_insert_points",
                                                    {K::TexelVec4, K::Storage, K::Storage, K::Storage, K::Storage},
                                                    sizeof(InsertParams), {kWorkgroup}});
  auto record = [&](const HashTable& table, const Scratch& scratch) {
    uint64_t first = 0;
    for (size_t b = 0; b < frame_sizes.size(); ++b) {
      const uint64_t count = frame_sizes[b];
      if (count == 0) continue;
      InsertParams p = baseParams(table);
      p.first_row = static_cast<uint32_t>(first);
      p.count = static_cast<uint32_t>(count);
      p.stride4 = static_cast<uint32_t>(points.stride() / 4);
      p.batch = static_cast<uint32_t>(b);
      p.voxel_size = voxel_size;
      stream.dispatchLinear(insert,
                            {points.rowView(first, count), table.keys(), table.values(), Scratch::whole(scratch.slots),
                             Scratch::whole(scratch.status)},
                            &p, (count + kWorkgroup - 1) / kWorkgroup, "sparse_insert_points");
      first += count;
    }
  };
  return build(stream, id, points.rows(), 1, options, what, "point", record);
}

MapBuild buildCoordinateMap(rt::Stream& stream, uint64_t id, const Tensor& coords, int32_t divisor,
                            int32_t out_stride, const HashTableOptions& options, const std::string& what) {
  if (!coords.defined() || coords.dtype() != DType::I32 || coords.cols() != 4) {
    throw InputError(what + ": coordinates must be an int32 tensor with 4 columns (batch, x, y, z)");
  }
  if (divisor < 1 || out_stride < 1) throw InputError(what + ": stride must be at least 1");
  rt::Context& ctx = stream.context();
  const rt::Pipeline& insert = ctx.pipelines().get({"sparse_insert_coords",
                                                    {K::TexelUvec4, K::Storage, K::Storage, K::Storage, K::Storage},
                                                    sizeof(InsertParams), {kWorkgroup}});
  auto record = [&](const HashTable& table, const Scratch& scratch) {
    InsertParams p = baseParams(table);
    p.count = static_cast<uint32_t>(coords.rows());
    p.stride4 = 1;
    p.divisor = divisor;
    stream.dispatchLinear(insert,
                          {coords.view(), table.keys(), table.values(), Scratch::whole(scratch.slots),
                           Scratch::whole(scratch.status)},
                          &p, (coords.rows() + kWorkgroup - 1) / kWorkgroup, "sparse_insert_coords");
  };
  return build(stream, id, coords.rows(), out_stride, options, what, "coordinate", record);
}

}  // namespace lightloc::ops::sparse
