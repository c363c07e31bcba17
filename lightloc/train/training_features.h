// The frozen encoder run over the training frames, once per augmentation pass, and what training
// keeps of it: the SCG feature buffer (one globally pooled feature per frame and pass, released
// 4.2) and the SCR descriptor cache (per frame and pass, up to `max_voxels_per_frame` stride-8
// voxels: descriptor and target world coordinate). Because the encoder is frozen, caching its
// output is exact for the augmentations drawn; the released code re-encodes every step with a
// fresh augmentation, which costs an encoder pass per frame and epoch (docs/training.md).
#pragma once

#include "lightloc/model/encoder.h"
#include "lightloc/model/frame_input.h"
#include "lightloc/train/row_store.h"
#include "lightloc/train/training_set.h"
#include "ops/sparse/sparse_pooling.h"

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace lightloc::train {

struct FeatureConfig {
  uint32_t passes = 2;                   // augmented encoder passes over the training frames (SCG buffer)
  uint32_t scr_passes = 2;               // of those, how many also fill the SCR descriptor cache
  uint32_t frames_per_batch = 8;         // frames voxelized and encoded together
  uint32_t max_voxels_per_frame = 1024;  // cached stride-8 voxels per frame and pass (random subset)
  model::AugmentConfig augment;
  ops::sparse::GlobalPoolMode pooling = ops::sparse::GlobalPoolMode::Average;
  uint64_t seed = 2089;
  uint64_t rows_per_chunk = 0;    // 0 = one storage binding; tests force small chunks
  double coordinate_scale = 1.0;  // targets are (world - mean) / coordinate_scale (the model's)
};

// One cached (frame, pass): where its voxels are in the descriptor and target stores.
struct CachedFrame {
  uint32_t frame = 0;       // index into TrainingSet::frames
  uint32_t pooled_row = 0;  // its row in the SCG buffer
  uint64_t first_row = 0;   // first row in descriptors / targets
  uint32_t rows = 0;
};

struct TrainingFeatures {
  std::unique_ptr<RowStore> pooled;                 // SCG buffer: passes * frames rows
  std::vector<uint32_t> pooled_frame;               // training frame of each pooled row
  std::unique_ptr<RowStore> descriptors;            // SCR cache: descriptors
  std::unique_ptr<RowStore> targets;                // SCR cache: mean-centred world xyz (same rows and chunks)
  std::vector<CachedFrame> cached;                  // SCR cache entries
  std::vector<std::vector<uint32_t>> frame_cached;  // per training frame: its entries in `cached`
  uint64_t encoded_frames = 0;
  double seconds = 0.0;
};

// RMS of the encoder's output features over up to `frames` training frames spread evenly over
// the set, without augmentation (calibrates a fresh encoder's output scale).
double encoderOutputRms(rt::Context& context, model::Encoder& encoder, const TrainingSet& set,
                        const model::VoxelConfig& voxels, uint32_t frames);

// Progress of the encoder passes: frames done of the total.
using FeatureProgress = std::function<void(uint64_t done, uint64_t total)>;

// Runs the passes; InputError naming the frame for an unreadable or empty scan.
TrainingFeatures encodeTrainingFeatures(rt::Context& context, model::Encoder& encoder, const TrainingSet& set,
                                        const model::VoxelConfig& voxels, const FeatureConfig& config,
                                        const FeatureProgress& progress = {});

}  // namespace lightloc::train
