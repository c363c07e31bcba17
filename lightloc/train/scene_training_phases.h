// The phases of one scene's training, each callable on its own (trainScene in scene_training.h
// runs them in order and adds checkpoints, the log and resume): the labels (K-means of the
// training positions), the model around the frozen encoder, the encoder passes
// (encodeTrainingFeatures, training_features.h), SCG (ScgTrainer), the level-2 classes
// (trainFineClassifier), the scene memory, and SCR (ScrTrainer).
#pragma once

#include "lightloc/model/lightloc_model.h"
#include "lightloc/train/kmeans.h"
#include "lightloc/train/scene_training.h"
#include "lightloc/train/training_features.h"
#include "lightloc/train/training_set.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::train {

// The training frames' class labels: a flat K-means (k1 = config.classes), or the two-level
// clustering when config.hierarchical_k2 > 0 (then `clusters` holds its level-1 part).
struct SceneClusters {
  Clustering clusters;
  HierarchicalClustering fine;  // empty unless hierarchical
  bool hierarchical = false;
  std::string summary;  // one line for the user ("K-means: 25 clusters of 450 training frames")
};

// Clusters the set's mean-centred positions (seed 0); `what` names the data in errors. InputError
// when there are fewer frames than classes or hierarchical classes without class guidance.
SceneClusters clusterTrainingFrames(const TrainingSet& set, const SceneTrainingConfig& config, const std::string& what);

// The voxelization the encoder reads (config's voxel size, else the manifest's); InputError when
// config.encoder_file was made for another input than config.encoder_input.
model::VoxelConfig sceneVoxelConfig(const SceneTrainingConfig& config, double manifest_voxel_size);

// The encoder's widths and initialisation: those of config.encoder_file when given, else
// config.encoder_config.
model::EncoderConfig sceneEncoderConfig(const SceneTrainingConfig& config);

// The model's configuration: the released heads around `encoder`, config's regressor, pooling,
// class guidance and hierarchy, and the regressor's coordinate unit (config's, else the RMS
// distance of the training positions from their mean, rounded up to whole metres, at least 1).
model::ModelConfig sceneModelConfig(const SceneTrainingConfig& config, const model::EncoderConfig& encoder,
                                    const model::VoxelConfig& voxels, const TrainingSet& set);

// Readies a freshly built model for the encoder passes: loads config.encoder_file's weights, or
// scales a fresh encoder's output to descriptors of RMS norm 1 over config.calibration_frames
// frames; sets the training mean and the class centres. Returns a line for the user (or empty).
std::string initialiseSceneModel(rt::Context& context, model::LightLocModel& model, const SceneTrainingConfig& config,
                                 const TrainingSet& set, const model::VoxelConfig& voxels, const SceneClusters& labels);

// The class of every row of the SCR descriptor cache (its frame's label; 0 for all without class
// guidance), in cache row order.
std::vector<uint32_t> cachedRowClasses(const TrainingFeatures& features, const SceneClusters& labels,
                                       bool class_guidance);

// Builds model.memory from the SCR cache (descriptors, targets in metres, row classes) on
// config.memory_dims principal axes; returns the log entry (rows, dims, seconds).
nlohmann::json buildSceneMemory(model::LightLocModel& model, const TrainingFeatures& features,
                                const std::vector<uint32_t>& row_class, const SceneTrainingConfig& config);

}  // namespace lightloc::train
