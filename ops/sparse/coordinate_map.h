// A coordinate map: the set of occupied cells of a sparse tensor at one tensor stride, as rows of
// (batch, x, y, z) in stride-1 voxel units (an N x 4 int32 Tensor, one ivec4 texel per row), with
// the device hash table that maps a coordinate back to its row. Maps are immutable once built;
// CoordinateManager owns them. The builders here run on the device and submit the stream once
// to learn the number of output rows (the only data-dependent size).
#pragma once

#include "ops/sparse/hash_table.h"
#include "ops/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace lightloc::ops::sparse {

class CoordinateMap {
 public:
  // Takes ownership of the built pieces; `host_coordinates` is the same data as `coordinates`.
  CoordinateMap(uint64_t id, int32_t tensor_stride, Tensor coordinates, HashTable table,
                std::vector<int32_t> host_coordinates);

  uint64_t id() const { return id_; }
  int32_t tensorStride() const { return tensor_stride_; }
  uint64_t rows() const { return coordinates_.rows(); }
  // rows x 4 int32: (batch, x, y, z), x, y, z multiples of tensorStride().
  const Tensor& coordinates() const { return coordinates_; }
  const std::vector<int32_t>& hostCoordinates() const { return host_; }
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
  std::vector<int32_t> host_;
  std::vector<uint64_t> batch_offsets_;
  uint32_t batches_ = 0;
};

// A freshly built map and, for each of its rows, the source row that represents it (the first
// source row with that coordinate), as a rows x 1 int32 Tensor.
struct MapBuild {
  std::shared_ptr<CoordinateMap> map;
  Tensor source_rows;
};

// Voxelizes float points (rows x >= 3 columns: x, y, z, ...) made of consecutive frames of
// `frame_sizes` points, frame b getting batch index b: v = floor(p / voxel_size), one row per
// occupied voxel in order of first occurrence. Throws InputError naming `what` and the point row
// when a voxel index does not fit the key (|v| > 32767, NaN) or the sizes do not add up.
MapBuild buildVoxelMap(rt::Stream& stream, uint64_t id, const Tensor& points, std::span<const uint64_t> frame_sizes,
                       float voxel_size, const HashTableOptions& options, const std::string& what);

// Builds the map of the cells floor(c / divisor) * divisor of integer coordinates `coords`
// (rows x 4 int32), in order of first occurrence, with tensor stride `out_stride`.
MapBuild buildCoordinateMap(rt::Stream& stream, uint64_t id, const Tensor& coords, int32_t divisor,
                            int32_t out_stride, const HashTableOptions& options, const std::string& what);

}  // namespace lightloc::ops::sparse
