// Coordinate-map builds: insert every source row's key (the smallest row wins each slot), flag
// the representatives, prefix-sum the flags into output rows (order of first occurrence), then
// scatter coordinates and turn slot values into output rows.
#include "ops/sparse/coordinate_map.h"

#include "base/error.h"
#include "ops/sparse/prefix_sum.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"
#include "runtime/transfer.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `InsertParams` in shaders/sparse_insert.comp.
struct InsertParams {
  uint32_t first_row, count, stride4, batch;
  float voxel_size;
  int32_t divisor;
  uint32_t slot_mask, start_mask;
  uint32_t limited;
};
static_assert(sizeof(InsertParams) == 36, "must match shaders/sparse_insert.comp");

// Mirrors `CompactParams` in shaders/sparse_compact.comp.
struct CompactParams {
  uint32_t count, limited;
};
static_assert(sizeof(CompactParams) == 8, "must match shaders/sparse_compact.comp");

using K = rt::BindingKind;

rt::BufferView whole(const std::shared_ptr<rt::Buffer>& b) { return {b, 0, b->size()}; }

}  // namespace

// Per-row scratch of one build; the stream holds it too until the submits that use it complete.
struct MapBuilder::Scratch {
  std::shared_ptr<rt::Buffer> slots, flags, rows, status, total;
  Scratch(rt::Context& ctx, uint64_t n, const std::string& what)
      : slots(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".slots")),
        flags(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".flags")),
        rows(std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(n, 1) * 4, what + ".rows")),
        status(std::make_shared<rt::Buffer>(ctx, 16, what + ".status")),
        total(std::make_shared<rt::Buffer>(ctx, 16, what + ".total")) {}
};

MapBuilder::MapBuilder(rt::Context& context, uint64_t source_rows, const HashTableOptions& options, std::string what,
                       std::string row_kind)
    : context_(context), n_(source_rows), what_(std::move(what)), row_kind_(std::move(row_kind)) {
  if (n_ > UINT32_MAX / 2) throw InputError(what_ + ": " + std::to_string(n_) + " rows are too many for one map");
  const uint64_t row_bytes_limit = context.limits().max_storage_buffer_range / 16;  // coordinates: 16 bytes a row
  if (n_ > row_bytes_limit) {
    throw InputError(what_ + ": " + std::to_string(n_) + " rows exceed one storage binding; split the batch");
  }
  table_ = HashTable(context, what_ + ".hash", n_, options);
  scratch_ = std::make_unique<Scratch>(context, n_, what_);
}

MapBuilder::~MapBuilder() = default;

void MapBuilder::recordClear(rt::Stream& stream) {
  table_.recordClear(stream);
  stream.fill({scratch_->status, 0, 4}, 0u);
  stream.fill({scratch_->status, 4, 4}, 0xFFFFFFFFu);
  stream.fill(whole(scratch_->total), 0u);
}

void MapBuilder::recordCount(rt::Stream& stream, const MapBuilder* rows_of) {
  if (n_ == 0) return;
  const rt::Pipeline& flags = context_.pipelines().get(
      {"sparse_flags", {K::Storage, K::Storage, K::Storage, K::Storage}, sizeof(CompactParams), {kWorkgroup}});
  CompactParams params{static_cast<uint32_t>(n_), rows_of ? 1u : 0u};
  // Without a limit the flags buffer stands in for the unread Limit binding.
  const rt::BufferView limit = rows_of ? whole(rows_of->scratch_->total) : whole(scratch_->flags);
  stream.dispatchLinear(flags, {whole(scratch_->slots), table_.values(), whole(scratch_->flags), limit}, &params,
                        (n_ + kWorkgroup - 1) / kWorkgroup, "sparse_flags");
  exclusivePrefixSum(stream, whole(scratch_->flags), n_, whole(scratch_->rows), whole(scratch_->total));
}

void MapBuilder::recordPoints(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes,
                              float voxel_size) {
  if (points.rows() != n_) throw Error(what_ + ": the builder was sized for another point count");
  recordClear(stream);
  const rt::Pipeline& insert = context_.pipelines().get({"sparse_insert_points",
                                                         {K::TexelVec4, K::Storage, K::Storage, K::Storage, K::Storage},
                                                         sizeof(InsertParams),
                                                         {kWorkgroup}});
  uint64_t first = 0;
  for (size_t b = 0; b < frame_sizes.size(); ++b) {
    const uint64_t count = frame_sizes[b];
    if (count == 0) continue;
    InsertParams p{};
    p.slot_mask = table_.slotMask();
    p.start_mask = table_.startMask();
    p.first_row = static_cast<uint32_t>(first);
    p.count = static_cast<uint32_t>(count);
    p.stride4 = static_cast<uint32_t>(points.stride() / 4);
    p.batch = static_cast<uint32_t>(b);
    p.voxel_size = voxel_size;
    stream.dispatchLinear(
        insert,
        {points.rowView(first, count), table_.keys(), table_.values(), whole(scratch_->slots), whole(scratch_->status)},
        &p, (count + kWorkgroup - 1) / kWorkgroup, "sparse_insert_points");
    first += count;
  }
  recordCount(stream, nullptr);
}

void MapBuilder::recordCoordinates(rt::Stream& stream, const Tensor& coords, int32_t divisor,
                                   const MapBuilder* rows_of) {
  if (coords.rows() != n_) throw Error(what_ + ": the builder was sized for another row count");
  if (rows_of && rows_of->n_ != n_) throw Error(what_ + ": the source map has another capacity");
  recordClear(stream);
  if (n_ > 0) {
    const rt::Pipeline& insert =
        context_.pipelines().get({"sparse_insert_coords",
                                  {K::TexelUvec4, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage},
                                  sizeof(InsertParams),
                                  {kWorkgroup}});
    InsertParams p{};
    p.slot_mask = table_.slotMask();
    p.start_mask = table_.startMask();
    p.count = static_cast<uint32_t>(n_);
    p.stride4 = 1;
    p.divisor = divisor;
    p.limited = rows_of ? 1u : 0u;
    const rt::BufferView limit = rows_of ? whole(rows_of->scratch_->total) : whole(scratch_->status);
    stream.dispatchLinear(
        insert, {coords.view(), table_.keys(), table_.values(), whole(scratch_->slots), whole(scratch_->status), limit},
        &p, (n_ + kWorkgroup - 1) / kWorkgroup, "sparse_insert_coords");
  }
  recordCount(stream, rows_of);
}

uint64_t MapBuilder::checkedRows() const {
  uint32_t status[2] = {0, 0};
  rt::readBuffer(*scratch_->status, 0, status, sizeof(status));
  uint32_t total_rows = 0;
  rt::readBuffer(*scratch_->total, 0, &total_rows, sizeof(total_rows));
  if (status[0] & kStatusOutOfRange) {
    throw InputError(what_ + ": " + row_kind_ + " row " + std::to_string(status[1]) +
                     " has a coordinate outside the packable range (x, y, z in [" + std::to_string(kAxisMin) + ", " +
                     std::to_string(kAxisMax) + "] voxels, batch in [0, " + std::to_string(kBatchLimit - 1) +
                     "], finite)");
  }
  if (status[0] & kStatusTableFull) {
    throw Error(what_ + ": hash table with " + std::to_string(table_.capacity()) + " slots is full at " + row_kind_ +
                " row " + std::to_string(status[1]));
  }
  return total_rows;
}

uint64_t MapBuilder::rowsBefore(uint64_t source_row) const {
  if (source_row >= n_) return checkedRows();
  uint32_t before = 0;
  rt::readBuffer(*scratch_->rows, source_row * 4, &before, sizeof(before));
  return before;
}

void MapBuilder::recordScatterInto(rt::Stream& stream, const Tensor& coords, const Tensor& sources) const {
  if (n_ == 0) return;
  const rt::Pipeline& scatter =
      context_.pipelines().get({"sparse_scatter",
                                {K::Storage, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage, K::Storage},
                                sizeof(CompactParams),
                                {kWorkgroup}});
  CompactParams params{static_cast<uint32_t>(n_), 0u};
  stream.dispatchLinear(scatter,
                        {whole(scratch_->slots), table_.values(), whole(scratch_->flags), whole(scratch_->rows),
                         table_.keys(), coords.view(), sources.view()},
                        &params, (n_ + kWorkgroup - 1) / kWorkgroup, "sparse_scatter");
}

std::pair<Tensor, Tensor> MapBuilder::recordScatter(rt::Stream& stream) const {
  const uint64_t out_rows = checkedRows();
  Tensor coords(context_, what_ + ".coordinates", out_rows, 4, DType::I32);
  Tensor source(context_, what_ + ".source_rows", out_rows, 1, DType::I32);
  recordScatterInto(stream, coords, source);
  return {std::move(coords), std::move(source)};
}

HashTable MapBuilder::takeTable() { return std::move(table_); }

CoordinateMap::CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                             std::vector<int32_t> host_coordinates)
    : id_(id),
      tensor_stride_(tensor_stride),
      coordinates_(std::move(coordinates)),
      table_(std::move(table)),
      host_(std::move(host_coordinates)),
      host_ready_(true) {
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

CoordinateMap::CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                             std::vector<uint64_t> batch_offsets)
    : id_(id),
      tensor_stride_(tensor_stride),
      coordinates_(std::move(coordinates)),
      table_(std::move(table)),
      batch_offsets_(std::move(batch_offsets)) {
  if (batch_offsets_.empty() || batch_offsets_.front() != 0 || batch_offsets_.back() != coordinates_.rows() ||
      !std::is_sorted(batch_offsets_.begin(), batch_offsets_.end())) {
    throw Error("coordinate map: batch offsets do not cover its " + std::to_string(coordinates_.rows()) + " rows");
  }
  batches_ = static_cast<uint32_t>(batch_offsets_.size() - 1);
}

const std::vector<int32_t>& CoordinateMap::hostCoordinates() const {
  if (!host_ready_) {
    host_ = coordinates_.downloadInts();
    host_ready_ = true;
  }
  return host_;
}

void checkPoints(const Tensor& points, std::span<const uint64_t> frame_sizes, float voxel_size,
                 const std::string& what) {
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
}

namespace {

// Submits, scatters, submits again and downloads the coordinates: one map, built alone.
MapBuild finishAlone(rt::Stream& stream, MapBuilder& builder, uint64_t id, int32_t out_stride) {
  stream.submitAndWait();
  auto [coords, source] = builder.recordScatter(stream);
  if (coords.rows() > 0) stream.submitAndWait();
  std::vector<int32_t> host = coords.downloadInts();
  auto map = std::make_shared<CoordinateMap>(id, out_stride, std::move(coords), builder.takeTable(), std::move(host));
  return {std::move(map), std::move(source)};
}

}  // namespace

MapBuild buildCoordinateMap(rt::Stream& stream, uint64_t id, const Tensor& coords, int32_t divisor, int32_t out_stride,
                            const HashTableOptions& options, const std::string& what) {
  if (!coords.defined() || coords.dtype() != DType::I32 || coords.cols() != 4) {
    throw InputError(what + ": coordinates must be an int32 tensor with 4 columns (batch, x, y, z)");
  }
  if (divisor < 1 || out_stride < 1) throw InputError(what + ": stride must be at least 1");
  MapBuilder builder(stream.context(), coords.rows(), options, what, "coordinate");
  builder.recordCoordinates(stream, coords, divisor);
  return finishAlone(stream, builder, id, out_stride);
}

}  // namespace lightloc::ops::sparse
