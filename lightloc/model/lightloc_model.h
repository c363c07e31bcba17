// A whole LightLoc model for one scene: the frozen encoder, the classification head (SCG), the
// regression head (SCR), the voxelization, the training mean that centres world coordinates and
// the K-means centres of the training positions, and optionally the level-2 classifier of the
// hierarchical classification (paper Sec. 3.2) with its k1 * k2 fine centres. Saved as one tensor
// file (docs/checkpoint.md): tensors "encoder.*", "cls_heads.*", "reg_heads.*" (the names test.py
// merges the released files into), "cls2_heads.*" when hierarchical, and metadata
// {"kind": "lightloc-model", "config", "mean", "centres", "fine_centres" (hierarchical only), ...}.
#pragma once

#include "lightloc/model/classifier_head.h"
#include "lightloc/model/encoder.h"
#include "lightloc/model/frame_input.h"
#include "lightloc/model/hierarchical_head.h"
#include "lightloc/model/regressor_head.h"
#include "lightloc/model/scene_map.h"
#include "lightloc/model/scene_memory.h"
#include "ops/gather.h"
#include "ops/sparse/sparse_pooling.h"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::model {

// How the model turns a voxel's [class, descriptor] into a world coordinate: the released MLP
// regression head, or the scene memory (nearest stored descriptor of the predicted class).
enum class RegressorKind { kMlp, kMemory };

// Everything that fixes the model's shapes and its input.
struct ModelConfig {
  EncoderConfig encoder;
  ClassifierHeadConfig classifier;  // in_features = encoder out channels
  RegressorHeadConfig regressor;    // channels = classes + encoder out channels
  VoxelConfig voxels;
  // Global pooling of the descriptors before the classifier: average as released (matches the
  // released weights), max as the paper's figure.
  ops::sparse::GlobalPoolMode pooling = ops::sparse::GlobalPoolMode::Average;
  // Sample classification guidance on: the regressor's class channels carry the classifier's
  // normalised logits; off (the paper's "w/o SCG" ablation): they are zero.
  bool class_guidance = true;
  // The regressor predicts (world - mean) / coordinate_scale. 1 is the released code (metres);
  // a scale near the scene's extent puts targets near unit size, which trains much faster.
  float coordinate_scale = 1.0f;
  RegressorKind regressor_kind = RegressorKind::kMlp;  // "regressor_kind" (absent in older files: mlp)
  // The level-2 classifier; absent (files written before it existed) = no hierarchy. Its
  // in_features and level1_classes must equal the classifier's.
  std::optional<HierarchicalHeadConfig> hierarchy;

  // The released widths around `encoder` for k classes (regressor C = k + encoder out, H = 2C).
  static ModelConfig released(const EncoderConfig& encoder, uint64_t classes);
  // InputError naming `what` when widths do not chain (classifier input, regressor channels).
  void validate(const std::string& what) const;
  nlohmann::json toJson() const;
  // InputError naming `source` and the field for a missing or bad value.
  static ModelConfig fromJson(const nlohmann::json& j, const std::string& source);
};

// EncoderConfig <-> JSON ({"conv_planes": [...], "in_channels": 3}); shared with encoder files.
nlohmann::json encoderConfigToJson(const EncoderConfig& config);
EncoderConfig encoderConfigFromJson(const nlohmann::json& j, const std::string& source);

class LightLocModel {
 public:
  // Allocates all three networks with fresh weights (seeds from the configs).
  LightLocModel(rt::Context& context, const ModelConfig& config);

  const ModelConfig& config() const { return config_; }
  Encoder& encoder() { return *encoder_; }
  ClassifierHead& classifier() { return *classifier_; }
  RegressorHead& regressor() { return *regressor_; }
  uint64_t classes() const { return config_.classifier.classes; }
  // Whether the model has the level-2 classifier (config().hierarchy).
  bool hierarchical() const { return fine_classifier_ != nullptr; }
  // The level-2 classifier; Error when the model is not hierarchical.
  HierarchicalHead& fineClassifier();

  // World coordinates inside the model are relative to this point (the training mean).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  // K-means centres of the mean-centred training positions, one per class.
  std::vector<Eigen::Vector3d> centres;
  // Memory-regressor models only (config().regressor_kind): the stored training voxels.
  SceneMemory memory;
  // The training scans' surfaces for pose refinement (any regressor); empty: no refinement.
  SceneMap map;
  // Hierarchical models only: the k1 * k2 fine centres (mean-centred), flat index l1 * k2 + l2.
  std::vector<Eigen::Vector3d> fine_centres;

  // Writes the model atomically; `extra` is merged into the metadata (training summary).
  void save(const std::filesystem::path& path, const nlohmann::json& extra = {});
  // Reads a model file; InputError naming the file for another kind, a bad config, a wrong shape.
  static std::unique_ptr<LightLocModel> load(rt::Context& context, const std::filesystem::path& path);

 private:
  rt::Context& context_;
  ModelConfig config_;
  std::unique_ptr<Encoder> encoder_;
  std::unique_ptr<ClassifierHead> classifier_;
  std::unique_ptr<RegressorHead> regressor_;
  std::unique_ptr<HierarchicalHead> fine_classifier_;
};

// Writes a scene-agnostic encoder file (metadata kind "lightloc-encoder", tensors "encoder.*").
void saveEncoder(const std::filesystem::path& path, Encoder& encoder, const VoxelConfig& voxels,
                 const nlohmann::json& extra = {});
// What an encoder file says about itself.
// clang-tidy 14 reports any struct with an nlohmann::json member (a one-member struct does too):
// NOLINTNEXTLINE(bugprone-exception-escape)
struct EncoderFileInfo {
  EncoderConfig config;
  VoxelConfig voxels;
  nlohmann::json metadata;
};
// Reads the header of an encoder file (or of a model file: its encoder part).
EncoderFileInfo readEncoderInfo(const std::filesystem::path& path);
// Loads the weights of an encoder or model file into `encoder` (same widths).
void loadEncoderWeights(const std::filesystem::path& path, Encoder& encoder);

// The per-frame and per-voxel outputs of the heads on an encoded batch (inference).
struct Prediction {
  ops::Tensor pooled;         // frames x encoder channels: the global feature
  ops::Tensor logits;         // frames x k
  ops::Tensor class_feature;  // frames x k: L2-normalised logits (the regressor's class input)
  ops::Tensor coordinates;    // rows x 3: predicted world coordinates, mean-centred
};

// Records the classifier and the regressor in inference mode on `batch`; valid after submit. For a
// memory-regressor model the coordinates are left to the memory search (they need the class:
// localize::MemoryPoseSearch, or memoryCoordinates for one class).
Prediction predict(rt::Stream& stream, LightLocModel& model, const EncodedBatch& batch);

// Records the regressor input [class_feature of the row's frame | descriptor] for `rows` rows
// (rows x (k + C)), where `row_frames` (GatherIndex over class_feature rows) names each row's
// frame and `descriptors` holds the rows' descriptors.
void regressorInput(rt::Stream& stream, const ops::Tensor& class_feature, const ops::GatherIndex& row_frames,
                    const ops::Tensor& descriptors, ops::Tensor& gathered_class, ops::Tensor& out);

// Records the level-2 classifier in inference mode on `pooled` (frames x C) conditioned on the
// host-computed level-1 softmax probabilities (frames x k1); returns its logits (frames x k2,
// owned by the head, valid after submit). Error when the model is not hierarchical.
const ops::Tensor& predictFine(rt::Stream& stream, LightLocModel& model, const ops::Tensor& pooled,
                               const std::vector<float>& level1_probabilities);

// A memory-regressor model's predicted coordinates (rows x 3, mean-centred metres) for one frame's
// downloaded descriptors, searched in class `predicted_class`.
std::vector<float> memoryCoordinates(const LightLocModel& model, const std::vector<float>& descriptors,
                                     uint32_t predicted_class);

// Softmax confidence per frame of the predicted class (host, from downloaded logits).
std::vector<std::pair<uint32_t, double>> classConfidence(const std::vector<float>& logits, uint64_t frames,
                                                         uint64_t classes);

}  // namespace lightloc::model
