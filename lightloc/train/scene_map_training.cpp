// Building a model's scene map from its training frames (see the header).
#include "lightloc/train/scene_map_training.h"

#include <future>

namespace lightloc::train {

model::SceneMap buildSceneMap(const TrainingSet& set, const model::VoxelConfig& voxels, double voxel_m,
                              const std::function<void(uint64_t, uint64_t)>& progress) {
  model::SceneMapBuilder builder(voxel_m);
  const uint64_t n = set.frames.size();
  if (n == 0) return builder.finish();
  // Reading the next scan overlaps laying the current one into the map.
  std::future<data::PointCloud> next = std::async(std::launch::async, [&set] { return set.loadPoints(0); });
  for (uint64_t f = 0; f < n; ++f) {
    const data::PointCloud cloud = next.get();
    if (f + 1 < n) next = std::async(std::launch::async, [&set, f] { return set.loadPoints(f + 1); });
    model::FrameBatch batch;
    batch.add(cloud.points, &set.frames[f].sensor_to_world, set.mean, model::Augmentation{}, voxels, set.describe(f));
    const std::vector<float>& w = batch.world();
    builder.add(
        Eigen::Map<const Eigen::Matrix3Xf>(w.data(), 3, static_cast<Eigen::Index>(w.size() / 3)).cast<double>());
    if (progress) progress(f + 1, n);
  }
  return builder.finish();
}

}  // namespace lightloc::train
