// Map ownership and caches.
#include "ops/sparse/coordinate_manager.h"

#include "base/error.h"
#include "runtime/context.h"

namespace lightloc::ops::sparse {

CoordinateManager::CoordinateManager(rt::Context& context, const HashTableOptions& options)
    : context_(context), options_(options) {
  requireInt64Atomics(context, "CoordinateManager");
}

Voxelization CoordinateManager::voxelize(rt::Stream& stream, const Tensor& points,
                                         std::span<const uint64_t> frame_sizes, float voxel_size) {
  return prepare(stream, points, frame_sizes, voxel_size, MapPlan{});
}

std::shared_ptr<const CoordinateMap> CoordinateManager::fromCoordinates(rt::Stream& stream,
                                                                        std::span<const int32_t> coordinates,
                                                                        int32_t tensor_stride) {
  const std::string what = "sparse coordinates";
  if (coordinates.size() % 4 != 0) {
    throw InputError(what + ": " + std::to_string(coordinates.size()) + " values are not rows of (b, x, y, z)");
  }
  if (tensor_stride < 1) throw InputError(what + ": tensor stride must be at least 1");
  for (size_t i = 0; i < coordinates.size(); ++i) {
    if (i % 4 != 0 && coordinates[i] % tensor_stride != 0) {
      throw InputError(what + ": row " + std::to_string(i / 4) + " has " + std::to_string(coordinates[i]) +
                       ", not a multiple of the tensor stride " + std::to_string(tensor_stride));
    }
  }
  Tensor coords(context_, "sparse coordinates", coordinates.size() / 4, 4, DType::I32);
  coords.uploadInts(coordinates);
  MapBuild b = buildCoordinateMap(stream, next_id_++, coords, 1, tensor_stride, options_, what);
  maps_.push_back(b.map);
  return b.map;
}

std::shared_ptr<const CoordinateMap> CoordinateManager::strided(rt::Stream& stream,
                                                                const std::shared_ptr<const CoordinateMap>& in,
                                                                int32_t factor) {
  if (factor < 1) throw InputError("strided coordinate map: factor must be at least 1");
  if (factor == 1) return in;
  const auto key = std::make_pair(in->id(), factor);
  if (auto it = strided_.find(key); it != strided_.end()) return it->second;
  const int32_t out_stride = in->tensorStride() * factor;
  MapBuild b = buildCoordinateMap(stream, next_id_++, in->coordinates(), out_stride, out_stride, options_,
                                  "stride-" + std::to_string(out_stride) + " coordinate map");
  strided_[key] = b.map;
  maps_.push_back(b.map);
  return b.map;
}

const KernelMap& CoordinateManager::kernelMap(rt::Stream& stream, const std::shared_ptr<const CoordinateMap>& in,
                                              int32_t kernel_size, int32_t stride) {
  if (stride != 1 && stride != 2) {
    throw InputError("sparse kernel map: stride " + std::to_string(stride) + " is not supported (1 or 2)");
  }
  const auto key = std::make_tuple(in->id(), kernel_size, stride);
  if (auto it = kernel_maps_.find(key); it != kernel_maps_.end()) return *it->second;
  auto km = std::make_unique<KernelMap>();
  km->in = in;
  km->out = strided(stream, in, stride);
  km->kernel_size = kernel_size;
  km->stride = stride;
  km->nbr = buildNeighbourTable(stream, *km->out, *in, kernel_size, in->tensorStride(),
                                "kernel map k" + std::to_string(kernel_size) + " s" + std::to_string(stride));
  if (kernel_size > 1) km->tiled = tileByNeighbourMask(stream, km->nbr, "kernel map");
  ++kernel_maps_built_;
  return *(kernel_maps_[key] = std::move(km));
}

const Tensor& CoordinateManager::transposed(rt::Stream& stream, const KernelMap& map) {
  if (map.stride == 1) throw Error("CoordinateManager::transposed: stride-1 kernel maps are their own transpose");
  const auto key = std::make_tuple(map.in->id(), map.kernel_size, map.stride);
  auto it = kernel_maps_.find(key);
  if (it == kernel_maps_.end() || it->second.get() != &map) {
    throw Error("CoordinateManager::transposed: the kernel map was not built by this manager");
  }
  KernelMap& owned = *it->second;
  if (!owned.nbr_transposed.defined()) {
    owned.nbr_transposed = buildNeighbourTable(stream, *map.in, *map.out, map.kernel_size, -map.in->tensorStride(),
                                               "transposed kernel map k" + std::to_string(map.kernel_size));
    if (map.kernel_size > 1) {
      owned.tiled_transposed = tileByNeighbourMask(stream, owned.nbr_transposed, "transposed kernel map");
    }
  }
  return map.nbr_transposed;
}

const PairList& CoordinateManager::pairList(rt::Stream& stream, const KernelMap& map) {
  const auto key = std::make_tuple(map.in->id(), map.kernel_size, map.stride);
  auto it = kernel_maps_.find(key);
  if (it == kernel_maps_.end() || it->second.get() != &map) {
    throw Error("CoordinateManager::pairList: the kernel map was not built by this manager");
  }
  KernelMap& owned = *it->second;
  if (!owned.pairs_tried) {
    owned.pairs = recordPairList(stream, owned.nbr, "kernel map k" + std::to_string(map.kernel_size));
    owned.pairs_tried = true;
  }
  return owned.pairs;
}

}  // namespace lightloc::ops::sparse
