// The phases of one scene's training that are not a trainer of their own (scene_training_phases.h).
#include "lightloc/train/scene_training_phases.h"

#include "base/error.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

namespace lightloc::train {

SceneClusters clusterTrainingFrames(const TrainingSet& set, const SceneTrainingConfig& config,
                                    const std::string& what) {
  if (set.frames.size() < config.classes) {
    throw InputError(what + ": " + std::to_string(set.frames.size()) + " training frames for " +
                     std::to_string(config.classes) + " classes; use fewer classes (--classes)");
  }
  SceneClusters out;
  out.hierarchical = config.hierarchical_k2 > 0;
  if (out.hierarchical && !config.class_guidance) {
    throw InputError("train: hierarchical classification needs the level-1 classifier (class guidance on)");
  }
  KMeansOptions km;
  km.seed = 0;
  km.what = what + " training positions";
  const std::string frames = std::to_string(set.frames.size()) + " training frames";
  if (out.hierarchical) {
    out.fine = kmeansHierarchical(set.positions(), static_cast<int>(config.classes),
                                  static_cast<int>(config.hierarchical_k2), km);
    out.clusters.centres = out.fine.level1_centres;
    out.clusters.labels = out.fine.level1_labels;
    out.summary = "Hierarchical K-means: " + std::to_string(config.classes) + " x " +
                  std::to_string(config.hierarchical_k2) + " clusters of " + frames;
  } else {
    out.clusters = kmeans(set.positions(), static_cast<int>(config.classes), km);
    out.summary = "K-means: " + std::to_string(config.classes) + " clusters of " + frames;
  }
  return out;
}

model::VoxelConfig sceneVoxelConfig(const SceneTrainingConfig& config, double manifest_voxel_size) {
  model::VoxelConfig voxels;
  voxels.voxel_size = config.voxel_size.value_or(static_cast<float>(manifest_voxel_size));
  voxels.flip_z = config.flip_z;
  voxels.input = config.encoder_input;
  if (!config.encoder_file.empty()) {
    const model::EncoderInput made_for = model::readEncoderInfo(config.encoder_file).voxels.input;
    if (made_for != voxels.input) {
      throw InputError(config.encoder_file.string() + ": the encoder was made for input '" +
                       model::encoderInputName(made_for) + "', not '" + model::encoderInputName(voxels.input) +
                       "' (--encoder-input)");
    }
  }
  return voxels;
}

model::EncoderConfig sceneEncoderConfig(const SceneTrainingConfig& config) {
  if (config.encoder_file.empty()) return config.encoder_config;
  return model::readEncoderInfo(config.encoder_file).config;
}

model::ModelConfig sceneModelConfig(const SceneTrainingConfig& config, const model::EncoderConfig& encoder,
                                    const model::VoxelConfig& voxels, const TrainingSet& set) {
  model::ModelConfig mc = model::ModelConfig::released(encoder, config.classes);
  mc.voxels = voxels;
  mc.pooling = config.pooling;
  mc.class_guidance = config.class_guidance;
  mc.regressor_kind = config.regressor;
  if (config.hierarchical_k2 > 0) {
    model::HierarchicalHeadConfig hc;
    hc.in_features = mc.classifier.in_features;
    hc.level1_classes = config.classes;
    hc.classes = config.hierarchical_k2;
    hc.hyper_hidden = config.fine_hyper_hidden;
    hc.hidden = config.fine_hidden;
    mc.hierarchy = hc;
  }
  if (config.coordinate_scale) {
    mc.coordinate_scale = *config.coordinate_scale;
  } else if (!set.frames.empty()) {
    double sq = 0.0;
    for (const Eigen::Vector3d& p : set.positions()) sq += p.squaredNorm();
    mc.coordinate_scale = static_cast<float>(std::max(1.0, std::ceil(std::sqrt(sq / set.frames.size()))));
  }
  return mc;
}

std::string initialiseSceneModel(rt::Context& context, model::LightLocModel& model, const SceneTrainingConfig& config,
                                 const TrainingSet& set, const model::VoxelConfig& voxels,
                                 const SceneClusters& labels) {
  std::string line;
  if (!config.encoder_file.empty()) {
    model::loadEncoderWeights(config.encoder_file, model.encoder());
  } else if (config.calibration_frames > 0) {
    const double rms = encoderOutputRms(context, model.encoder(), set, voxels, config.calibration_frames);
    const double norm = rms * std::sqrt(double(model.encoder().outChannels()));
    if (norm > 0.0) model.encoder().scaleOutput(static_cast<float>(1.0 / norm));
    char text[112];
    std::snprintf(text, sizeof text, "Fresh encoder: descriptor RMS norm %.3g on %u frames, scaled to 1", norm,
                  std::min<uint32_t>(config.calibration_frames, static_cast<uint32_t>(set.frames.size())));
    line = text;
  }
  model.mean = set.mean;
  for (uint32_t c = 0; c < config.classes; ++c) model.centres[c] = labels.clusters.centres.row(c).transpose();
  if (labels.hierarchical) {
    for (size_t c = 0; c < model.fine_centres.size(); ++c) {
      model.fine_centres[c] = labels.fine.centres.row(static_cast<Eigen::Index>(c)).transpose();
    }
  }
  return line;
}

std::vector<uint32_t> cachedRowClasses(const TrainingFeatures& features, const SceneClusters& labels,
                                       bool class_guidance) {
  std::vector<uint32_t> row_class(features.descriptors ? features.descriptors->rows() : 0, 0);
  for (const CachedFrame& entry : features.cached) {
    const auto cls = static_cast<uint32_t>(class_guidance ? labels.clusters.labels[entry.frame] : 0);
    for (uint64_t r = 0; r < entry.rows; ++r) row_class[entry.first_row + r] = cls;
  }
  return row_class;
}

nlohmann::json buildSceneMemory(model::LightLocModel& model, const TrainingFeatures& features,
                                const std::vector<uint32_t>& row_class, const SceneTrainingConfig& config) {
  const auto start = std::chrono::steady_clock::now();
  const std::vector<float> descriptors = features.descriptors->download();
  std::vector<float> coordinates = features.targets->download();
  // The cache holds targets in the regressor's unit; the memory answers in metres.
  for (float& v : coordinates) v *= model.config().coordinate_scale;
  model.memory = model::SceneMemory::build(model.encoder().outChannels(), config.classes, descriptors, coordinates,
                                           row_class, config.memory_dims);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return {{"rows", model.memory.rows()}, {"dims", model.memory.dims()}, {"seconds", seconds}};
}

}  // namespace lightloc::train
