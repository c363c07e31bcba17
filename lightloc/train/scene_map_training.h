// The scene map a trained model carries for pose refinement: every training scan laid into the
// world with its pose, as the targets are (z-flipped first when the model flips), thinned to one
// centroid per cell (model::SceneMap).
#pragma once

#include "lightloc/model/frame_input.h"
#include "lightloc/model/scene_map.h"
#include "lightloc/train/training_set.h"

#include <cstdint>
#include <functional>

namespace lightloc::train {

// Builds the map of `set` with cells of `voxel_m` metres; `progress(done, total)` after each
// frame. InputError naming the frame for an unreadable scan.
model::SceneMap buildSceneMap(const TrainingSet& set, const model::VoxelConfig& voxels, double voxel_m,
                              const std::function<void(uint64_t, uint64_t)>& progress = {});

}  // namespace lightloc::train
