// The coordinate manager: creates and owns the coordinate maps of a network's sparse tensors and
// caches what is derived from them, as MinkowskiEngine's CoordinateMapManager does: strided maps
// by (map, factor) and kernel maps by (input map, kernel size, stride), so that the many stride-1
// 3x3x3 convolutions at one tensor stride share one kernel map.
#pragma once

#include "ops/sparse/coordinate_map.h"
#include "ops/sparse/hash_table.h"
#include "ops/sparse/kernel_map.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <tuple>
#include <utility>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops::sparse {

// Result of voxelization: the stride-1 map and, per voxel, the index of its representative
// point (the first point of the voxel in input order), a rows x 1 int32 Tensor.
struct Voxelization {
  std::shared_ptr<const CoordinateMap> map;
  Tensor point_rows;
};

// A kernel map named by its input map's tensor stride (the maps of one voxelization).
struct KernelMapKey {
  int32_t tensor_stride = 1;
  int32_t kernel_size = 3;
  int32_t stride = 1;
};

// Every map a network needs on voxelized frames, known before the frames arrive (e.g.
// model::Encoder::mapPlan()), so that prepare() builds them all together.
struct MapPlan {
  std::vector<int32_t> tensor_strides;    // strided maps to build (the kernel maps' are added)
  std::vector<KernelMapKey> kernel_maps;  // each with its mask-ordered copy (kernel size > 1)
  bool transposed = false;                // also the transposed tables of strided kernel maps
};

class CoordinateManager {
 public:
  // `options` sizes every hash table (tests force tiny capacities and collisions through it).
  explicit CoordinateManager(rt::Context& context, const HashTableOptions& options = {});

  // Voxelizes float points (rows x >= 3 columns: x, y, z, ...) made of consecutive frames of
  // `frame_sizes` points, frame b getting batch index b: v = floor(p / voxel_size), one row per
  // occupied voxel in order of first occurrence. Throws InputError naming the points and the point
  // row when a voxel index does not fit the key (|v| > 32767, NaN) or the sizes do not add up.
  // Submits the stream twice.
  Voxelization voxelize(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes,
                        float voxel_size);
  // voxelize() and every map of `plan` in two submits: each coarser map is built from the rows of
  // a finer one in the same submit as the voxels (the same cells, in the same order, as strided()
  // gives), then the kernel maps; all land in the caches, so that a network recorded next
  // builds nothing. The mask-ordered tables are permuted by commands recorded on `stream` (valid
  // after its next submit). Errors as voxelize(); InputError for a kernel map the plan cannot hold.
  Voxelization prepare(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes,
                       float voxel_size, const MapPlan& plan);
  // A map from host coordinates (b, x, y, z per row, multiples of tensor_stride); duplicates keep
  // their first occurrence. Throws InputError for coordinates off the stride grid. Submits.
  std::shared_ptr<const CoordinateMap> fromCoordinates(rt::Stream& stream, std::span<const int32_t> coordinates,
                                                       int32_t tensor_stride);
  // The cells floor(c / (f s)) * (f s) of `in` (tensor stride s), in order of first occurrence
  // of their input rows; cached. Submits the stream on first use.
  std::shared_ptr<const CoordinateMap> strided(rt::Stream& stream, const std::shared_ptr<const CoordinateMap>& in,
                                               int32_t factor);
  // The kernel map of a kernel_size^3 convolution with `stride` (1 or 2) on `in`, with its
  // mask-ordered copy (kernel size 3); cached. Submits the stream on first use.
  const KernelMap& kernelMap(rt::Stream& stream, const std::shared_ptr<const CoordinateMap>& in, int32_t kernel_size,
                             int32_t stride);
  // The transposed table of a strided kernel map and its mask-ordered copy (cached in `map`;
  // submits on first use); stride-1 maps need none.
  const Tensor& transposed(rt::Stream& stream, const KernelMap& map);

  // The pair list of a kernel map (ops/sparse/pair_list.h), recorded on `stream` on first use and
  // cached in `map`; undefined where the map is too large for one (its users keep map order).
  const PairList& pairList(rt::Stream& stream, const KernelMap& map);
  rt::Context& context() const { return context_; }
  // Number of kernel maps built so far (tests check the cache).
  uint64_t kernelMapsBuilt() const { return kernel_maps_built_; }

 private:
  rt::Context& context_;
  HashTableOptions options_;
  uint64_t next_id_ = 1;
  uint64_t kernel_maps_built_ = 0;
  std::vector<std::shared_ptr<const CoordinateMap>> maps_;
  std::map<std::pair<uint64_t, int32_t>, std::shared_ptr<const CoordinateMap>> strided_;
  std::map<std::tuple<uint64_t, int32_t, int32_t>, std::unique_ptr<KernelMap>> kernel_maps_;
};

}  // namespace lightloc::ops::sparse
