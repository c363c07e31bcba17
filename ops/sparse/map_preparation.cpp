// CoordinateManager::prepare: every coordinate map and kernel map of a plan in two submits (all
// maps whole, then the neighbour tables on their exact row counts), instead of one or two per map.
#include "ops/sparse/coordinate_manager.h"

#include "base/error.h"
#include "runtime/context.h"

#include <algorithm>
#include <map>
#include <set>
#include <tuple>

namespace lightloc::ops::sparse {

namespace {

constexpr int32_t kMaxPlanStride = 1 << 12;

// Where each frame's rows start in a map whose source rows start at `source_offsets` (frames + 1
// values; the points of consecutive frames, or a finer map's offsets): frame b's rows follow the
// rows whose first source row lies in an earlier frame.
std::vector<uint64_t> offsetsAfter(const MapBuilder& builder, const std::vector<uint64_t>& source_offsets) {
  std::vector<uint64_t> offsets;
  offsets.reserve(source_offsets.size());
  for (uint64_t o : source_offsets) offsets.push_back(builder.rowsBefore(o));
  return offsets;
}

// Trailing empty frames are dropped, as the host-coordinate constructor does.
std::vector<uint64_t> trimmed(std::vector<uint64_t> offsets) {
  while (offsets.size() > 1 && offsets[offsets.size() - 2] == offsets.back()) offsets.pop_back();
  return offsets;
}

}  // namespace

Voxelization CoordinateManager::prepare(rt::Stream& stream, const Tensor& points, std::span<const uint64_t> frame_sizes,
                                        float voxel_size, const MapPlan& plan) {
  const std::string what = "voxelize '" + points.name() + "'";
  checkPoints(points, frame_sizes, voxel_size, what);
  std::set<int32_t> stride_set{1};
  auto addStride = [&](int32_t s, const char* field) {
    if (s < 1 || s > kMaxPlanStride) {
      throw InputError(std::string("map plan: ") + field + " " + std::to_string(s) + " must lie in [1, " +
                       std::to_string(kMaxPlanStride) + "]");
    }
    stride_set.insert(s);
  };
  for (int32_t s : plan.tensor_strides) addStride(s, "tensor stride");
  for (const KernelMapKey& k : plan.kernel_maps) {
    if (k.stride != 1 && k.stride != 2) {
      throw InputError("map plan: kernel map stride " + std::to_string(k.stride) + " is not supported (1 or 2)");
    }
    addStride(k.tensor_stride, "kernel map tensor stride");
    addStride(k.tensor_stride * k.stride, "kernel map output stride");
  }
  const std::vector<int32_t> strides(stride_set.begin(), stride_set.end());

  // Submit 1: every map's inserts, representative flags and prefix sums.
  // Submit 1: every map whole. The stride-1 map from the points, then each coarser map from the
  // rows of the coarsest finer map (stride dividing its own), scattered into capacity-sized
  // tensors in the same submit: rows past a map's device-side count are left unused.
  const uint64_t capacity = points.rows();
  struct Build {
    std::unique_ptr<MapBuilder> builder;
    Tensor coords, sources;  // capacity rows
    size_t finer = 0;        // index of the map its rows come from (stride 1: itself)
  };
  std::vector<Build> builds;
  for (size_t i = 0; i < strides.size(); ++i) {
    const int32_t s = strides[i];
    const std::string name = s == 1 ? what : "stride-" + std::to_string(s) + " coordinate map";
    Build b{std::make_unique<MapBuilder>(context_, capacity, options_, name, s == 1 ? "point" : "coordinate"),
            Tensor(context_, name + ".coordinates", capacity, 4, DType::I32),
            Tensor(context_, name + ".source_rows", capacity, 1, DType::I32), 0};
    if (s == 1) {
      b.builder->recordPoints(stream, points, frame_sizes, voxel_size);
    } else {
      for (size_t j = 0; j < i; ++j) {
        if (s % strides[j] == 0) b.finer = j;
      }
      const Build& f = builds[b.finer];
      b.builder->recordCoordinates(stream, f.coords, s, f.builder.get());
    }
    b.builder->recordScatterInto(stream, b.coords, b.sources);
    builds.push_back(std::move(b));
  }
  stream.submitAndWait();

  // Submit 2: the kernel maps (and their masks where the device tiles them).
  std::vector<uint64_t> point_offsets{0};
  for (uint64_t size : frame_sizes) point_offsets.push_back(point_offsets.back() + size);
  std::vector<std::vector<uint64_t>> offsets(strides.size());
  std::map<int32_t, std::shared_ptr<const CoordinateMap>> by_stride;
  Tensor voxel_sources;
  for (size_t i = 0; i < strides.size(); ++i) {  // stride 1 first: its errors name the point row
    Build& b = builds[i];
    const uint64_t rows = b.builder->checkedRows();
    offsets[i] = offsetsAfter(*b.builder, strides[i] == 1 ? point_offsets : offsets[b.finer]);
    auto exact = [&](const Tensor& t) {
      if (rows == capacity) return t;
      return rows == 0 ? Tensor(context_, t.name(), 0, t.cols(), DType::I32) : t.rowSlice(0, rows);
    };
    auto map = std::make_shared<CoordinateMap>(next_id_++, strides[i], exact(b.coords), b.builder->takeTable(),
                                               trimmed(offsets[i]));
    if (strides[i] == 1) voxel_sources = exact(b.sources);
    maps_.push_back(map);
    by_stride[strides[i]] = std::move(map);
  }
  for (int32_t a : strides) {
    for (int32_t b : strides) {
      if (b > a && b % a == 0) strided_[std::make_pair(by_stride.at(a)->id(), b / a)] = by_stride.at(b);
    }
  }
  struct PendingTiling {
    KernelMap* map;
    bool transposed;
    Tensor masks;
  };
  std::vector<PendingTiling> tilings;
  for (const KernelMapKey& k : plan.kernel_maps) {
    const std::shared_ptr<const CoordinateMap>& in = by_stride.at(k.tensor_stride);
    const auto key = std::make_tuple(in->id(), k.kernel_size, k.stride);
    if (kernel_maps_.count(key)) continue;
    auto km = std::make_unique<KernelMap>();
    km->in = in;
    km->out = by_stride.at(k.tensor_stride * k.stride);
    km->kernel_size = k.kernel_size;
    km->stride = k.stride;
    km->nbr = buildNeighbourTable(stream, *km->out, *in, k.kernel_size, in->tensorStride(),
                                  "kernel map k" + std::to_string(k.kernel_size) + " s" + std::to_string(k.stride));
    auto masksOf = [&](const Tensor& nbr, const char* name) {
      return tilesOnHost(nbr) ? Tensor{} : recordNeighbourMasks(stream, nbr, name);
    };
    if (k.kernel_size > 1) tilings.push_back({km.get(), false, masksOf(km->nbr, "kernel map")});
    if (plan.transposed && k.stride != 1) {
      km->nbr_transposed = buildNeighbourTable(stream, *in, *km->out, k.kernel_size, -in->tensorStride(),
                                               "transposed kernel map k" + std::to_string(k.kernel_size));
      if (k.kernel_size > 1) {
        tilings.push_back({km.get(), true, masksOf(km->nbr_transposed, "transposed kernel map")});
      }
    }
    ++kernel_maps_built_;
    kernel_maps_[key] = std::move(km);
  }
  stream.submitAndWait();

  // The host sorts the rows by mask; device permutations run in the caller's next submit.
  for (PendingTiling& t : tilings) {
    const Tensor& nbr = t.transposed ? t.map->nbr_transposed : t.map->nbr;
    const char* name = t.transposed ? "transposed kernel map" : "kernel map";
    TiledTable tiled;
    if (tilesOnHost(nbr)) {
      tiled = tileOnHost(nbr, name);
    } else {
      const std::vector<int32_t> masks = t.masks.defined() ? t.masks.downloadInts() : std::vector<int32_t>{};
      tiled = tileByMasks(stream, nbr, masks, name);
    }
    (t.transposed ? t.map->tiled_transposed : t.map->tiled) = std::move(tiled);
  }
  return {by_stride.at(1), std::move(voxel_sources)};
}

}  // namespace lightloc::ops::sparse
