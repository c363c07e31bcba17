// The coordinate manager: creates and owns the coordinate maps of a network's sparse tensors and
// caches what is derived from them, as MinkowskiEngine's CoordinateMapManager does: strided maps
// by (map, factor) and kernel maps by (input map, kernel size, stride), so that the many stride-1
// 3x3x3 convolutions at one tensor stride share one kernel map.
#pragma once

#include "ops/sparse/coordinate_map.h"
#include "ops/sparse/hash_table.h"
#include "ops/sparse/kernel_map.h"
#include "ops/tensor.h"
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

class CoordinateManager {
 public:
  // `options` sizes every hash table (tests force tiny capacities and collisions through it).
  explicit CoordinateManager(rt::Context& context, const HashTableOptions& options = {});

  // Voxelizes consecutive frames of points (see buildVoxelMap); submits the stream.
  Voxelization voxelize(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes,
                        float voxel_size);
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
  const KernelMap& kernelMap(rt::Stream& stream, const std::shared_ptr<const CoordinateMap>& in,
                             int32_t kernel_size, int32_t stride);
  // The transposed table of a strided kernel map and its mask-ordered copy (cached in `map`;
  // submits on first use); stride-1 maps need none.
  const Tensor& transposed(rt::Stream& stream, const KernelMap& map);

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
