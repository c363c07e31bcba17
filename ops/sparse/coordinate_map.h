// A coordinate map: the set of occupied cells of a sparse tensor at one tensor stride, as rows of
// (batch, x, y, z) in stride-1 voxel units (an N x 4 int32 Tensor, one ivec4 texel per row), with
// the device hash table that maps a coordinate back to its row. Maps are immutable once built;
// CoordinateManager owns them. The builders here run on the device and submit the stream once
// to learn the number of output rows (the only data-dependent size); MapBuilder splits a build at
// that submit so that several maps share it (CoordinateManager::prepare).
#pragma once

#include "ops/sparse/hash_table.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace lightloc::ops::sparse {

class CoordinateMap {
 public:
  // Takes ownership of the built pieces; `host_coordinates` is the same data as `coordinates`.
  CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                std::vector<int32_t> host_coordinates);
  // Takes ownership of pieces whose rows are grouped by batch with the given `batch_offsets`
  // (batches + 1 values); the host copy is downloaded on first use, so the device coordinates
  // must be written (their build submitted) before hostCoordinates() is called.
  CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                std::vector<uint64_t> batch_offsets);

  uint64_t id() const { return id_; }
  int32_t tensorStride() const { return tensor_stride_; }
  uint64_t rows() const { return coordinates_.rows(); }
  // rows x 4 int32: (batch, x, y, z), x, y, z multiples of tensorStride().
  const Tensor& coordinates() const { return coordinates_; }
  // The same rows on the host (downloaded once, on first use, for maps built by prepare()).
  const std::vector<int32_t>& hostCoordinates() const;
  const HashTable& table() const { return table_; }
  // Row offsets of each batch element (batches() + 1 values) when rows are grouped by batch in
  // increasing order (every builder keeps that order for grouped input); empty otherwise.
  const std::vector<uint64_t>& batchOffsets() const { return batch_offsets_; }
  // 1 + the largest batch index (0 for an empty map).
  uint32_t batches() const { return batches_; }

 private:
  uint64_t id_;
  int32_t tensor_stride_;
  Tensor coordinates_;
  HashTable table_;
  mutable std::vector<int32_t> host_;
  mutable bool host_ready_ = false;
  std::vector<uint64_t> batch_offsets_;
  uint32_t batches_ = 0;
};

// A freshly built map and, for each of its rows, the source row that represents it (the first
// source row with that coordinate), as a rows x 1 int32 Tensor.
struct MapBuild {
  std::shared_ptr<CoordinateMap> map;
  Tensor source_rows;
};

// One coordinate-map build split at its data-dependent size: record the inserts, the
// representative flags and their prefix sum, then either submit (once for many builders) and call
// checkedRows() and recordScatter(), or scatter into capacity-sized tensors in the same submit
// (recordScatterInto) and let a coarser build read them (rows_of). Owns the hash table (handed
// over by takeTable()) and the per-row scratch until it is destroyed.
class MapBuilder {
 public:
  // A build over `source_rows` rows (a capacity when the rows come from a map in the same
  // submit); `what` and `row_kind` ("point", "coordinate") name errors.
  MapBuilder(rt::Context& context, uint64_t source_rows, const HashTableOptions& options, std::string what,
             std::string row_kind);
  ~MapBuilder();
  MapBuilder(const MapBuilder&) = delete;
  MapBuilder& operator=(const MapBuilder&) = delete;

  // Records the first half for float points (voxels floor(p / voxel_size), frame b batch b;
  // checked by checkPoints).
  void recordPoints(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes, float voxel_size);
  // Records the first half for integer coordinates (rows x 4 int32, cells floor(c / divisor) *
  // divisor). With `rows_of`, `coords` is that builder's scatter target recorded earlier on the
  // same stream: only its first (device-counted) rows are read, the rest is capacity.
  void recordCoordinates(rt::Stream& stream, const Tensor& coords, int32_t divisor,
                         const MapBuilder* rows_of = nullptr);
  // After the submit: the output rows; InputError naming the first source row outside the packable
  // range, Error when the hash table is full.
  uint64_t checkedRows() const;
  // After the submit: the output rows whose source rows all lie before `source_row` (<= rows()).
  uint64_t rowsBefore(uint64_t source_row) const;
  // Records the scatter into coordinates (rows x 4) and source rows (rows x 1), returned.
  std::pair<Tensor, Tensor> recordScatter(rt::Stream& stream) const;
  // Records the scatter into tensors of at least source-rows rows (their first rows() rows).
  void recordScatterInto(rt::Stream& stream, const Tensor& coords, const Tensor& sources) const;
  HashTable takeTable();

 private:
  struct Scratch;
  rt::Context& context_;
  uint64_t n_;
  std::string what_, row_kind_;
  HashTable table_;
  std::unique_ptr<Scratch> scratch_;
  void recordClear(rt::Stream& stream);
  void recordCount(rt::Stream& stream, const MapBuilder* rows_of);
};

// Throws InputError naming `what` unless `points` are fp32 with >= 3 columns, the voxel size is
// positive and finite, and the frame sizes add up to the points' rows within the batch limit.
void checkPoints(const Tensor& points, std::span<const uint64_t> frame_sizes, float voxel_size,
                 const std::string& what);

// Builds the map of the cells floor(c / divisor) * divisor of integer coordinates `coords`
// (rows x 4 int32), in order of first occurrence, with tensor stride `out_stride`.
MapBuild buildCoordinateMap(rt::Stream& stream, uint64_t id, const Tensor& coords, int32_t divisor, int32_t out_stride,
                            const HashTableOptions& options, const std::string& what);

}  // namespace lightloc::ops::sparse
