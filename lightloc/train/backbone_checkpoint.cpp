// Checkpoints and the output file of backbone pre-training: one tensor file (ops/tensor/tensor_file.h,
// CRC-checked, written to a temporary name and renamed) holding the encoder ("encoder.*"), the
// heads ("heads.<scene>.*"), the AdamW moments ("adamw.m.<i>", "adamw.v.<i>") and metadata
// {"kind": "lightloc-backbone-checkpoint", "version", "config", "scenes", "steps_done", "history"}.
#include "base/error.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/train/backbone_trainer.h"
#include "lightloc/train/data_fingerprint.h"
#include "ops/nn/module.h"
#include "ops/tensor/tensor_file.h"

#include <string>

namespace lightloc::train {

namespace {

constexpr const char* kCheckpointKind = "lightloc-backbone-checkpoint";
constexpr int kCheckpointVersion = 1;

// Per scene, the fingerprint of its training data (data_fingerprint.h).
nlohmann::json dataOfScenes(const std::vector<BackboneScene>& scenes) {
  nlohmann::json data = nlohmann::json::array();
  for (const BackboneScene& s : scenes) data.push_back(dataFingerprint(s.sequences));
  return data;
}

std::string headPrefix(size_t scene) { return "heads." + std::to_string(scene) + "."; }

// The metadata value `key` of `file` at `path`, or an InputError naming both.
const nlohmann::json& required(const nlohmann::json& metadata, const std::string& key, const std::string& path) {
  if (!metadata.is_object() || !metadata.contains(key)) throw InputError(path + ": metadata: missing '" + key + "'");
  return metadata.at(key);
}

}  // namespace

void BackboneTrainer::saveCheckpoint(const std::filesystem::path& path) {
  ops::TensorFile file;
  nlohmann::json scenes = nlohmann::json::array(), history = nlohmann::json::array();
  for (const BackboneScene& s : scenes_) scenes.push_back(s.name);
  for (const BackboneEpochLog& e : history_) history.push_back(e.toJson());
  file.metadata = {{"kind", kCheckpointKind},      {"version", kCheckpointVersion},
                   {"config", config_.toJson()},   {"scenes", scenes},
                   {"steps_done", steps_done_},    {"history", history},
                   {"data", dataOfScenes(scenes_)}};
  ops::appendModuleTensors(file, *encoder_, "encoder.");
  for (size_t s = 0; s < heads_.size(); ++s) ops::appendModuleTensors(file, *heads_[s], headPrefix(s));
  for (size_t i = 0; i < values_.size(); ++i) {
    file.tensors.push_back(ops::toHost(optimizer_->firstMoments()[i], "adamw.m." + std::to_string(i)));
    file.tensors.push_back(ops::toHost(optimizer_->secondMoments()[i], "adamw.v." + std::to_string(i)));
  }
  ops::writeTensorFile(path, file);
}

void BackboneTrainer::loadCheckpoint(const std::filesystem::path& path) {
  const std::string source = path.string();
  const ops::TensorFile file = ops::readTensorFile(path);  // refuses truncated or corrupt files
  const nlohmann::json& meta = file.metadata;
  if (required(meta, "kind", source) != kCheckpointKind) {
    throw InputError(source + ": metadata.kind: '" + required(meta, "kind", source).dump() + "' is not a " +
                     kCheckpointKind);
  }
  if (required(meta, "version", source) != kCheckpointVersion) {
    throw InputError(source + ": metadata.version: " + meta.at("version").dump() + " is not supported");
  }
  if (required(meta, "config", source) != config_.toJson()) {
    throw InputError(source + ": metadata.config: the checkpoint was trained with another configuration: " +
                     meta.at("config").dump());
  }
  nlohmann::json scenes = nlohmann::json::array();
  for (const BackboneScene& s : scenes_) scenes.push_back(s.name);
  if (required(meta, "scenes", source) != scenes) {
    throw InputError(source + ": metadata.scenes: " + meta.at("scenes").dump() + " are not this run's " +
                     scenes.dump());
  }
  // Checkpoints from before the data fingerprint carry none and resume unchecked.
  if (meta.contains("data")) {
    const nlohmann::json& stored = meta.at("data");
    const nlohmann::json current = dataOfScenes(scenes_);
    for (size_t s = 0; s < scenes_.size(); ++s) {
      const std::string change =
          stored.is_array() && s < stored.size() ? describeDataChange(stored[s], current[s]) : "no fingerprint";
      if (!change.empty()) {
        throw InputError(source + ": metadata.data: the checkpoint was made on other training data of scene '" +
                         scenes_[s].name + "' (" + change + "); remove it or train without --resume");
      }
    }
  }
  const nlohmann::json& steps = required(meta, "steps_done", source);
  if (!steps.is_number_unsigned() || steps.get<uint64_t>() > totalSteps()) {
    throw InputError(source + ": metadata.steps_done: " + steps.dump() + " is not in [0, " +
                     std::to_string(totalSteps()) + "]");
  }
  std::vector<BackboneEpochLog> history;
  for (const nlohmann::json& e : required(meta, "history", source)) {
    try {
      BackboneEpochLog log{e.at("epoch").get<uint32_t>(), e.at("scene_losses").get<std::vector<double>>(),
                           e.at("seconds").get<double>(), e.at("frames").get<uint64_t>()};
      if (e.contains("step_parts_seconds")) {  // an epoch trained by several ranks
        const nlohmann::json& parts = e.at("step_parts_seconds");
        log.ranks = e.at("ranks").get<int>();
        log.compute_seconds = parts.at("compute").get<double>();
        log.staging_seconds = parts.at("staging").get<double>();
        log.reduce_seconds = parts.at("exchange").get<double>();
      }
      history.push_back(log);
    } catch (const nlohmann::json::exception& ex) {
      throw InputError(source + ": metadata.history: " + ex.what());
    }
  }
  ops::loadModuleTensors(file, *encoder_, "encoder.", source);
  for (size_t s = 0; s < heads_.size(); ++s) ops::loadModuleTensors(file, *heads_[s], headPrefix(s), source);
  for (size_t i = 0; i < values_.size(); ++i) {
    ops::Tensor m = optimizer_->firstMoments()[i], v = optimizer_->secondMoments()[i];  // share the buffers
    ops::toDevice(file.get("adamw.m." + std::to_string(i), source), m, source);
    ops::toDevice(file.get("adamw.v." + std::to_string(i), source), v, source);
  }
  steps_done_ = steps.get<uint64_t>();
  history_ = std::move(history);
}

void BackboneTrainer::saveEncoderFile(const std::filesystem::path& path, double training_seconds) {
  nlohmann::json scenes = nlohmann::json::array(), history = nlohmann::json::array();
  for (const BackboneScene& s : scenes_) scenes.push_back({{"name", s.name}, {"frames", s.frames()}});
  for (const BackboneEpochLog& e : history_) history.push_back(e.toJson());
  const nlohmann::json summary = {{"method", "multi-head backbone pre-training (LightLoc supplementary A)"},
                                  {"scenes", scenes},
                                  {"config", config_.toJson()},
                                  {"steps", steps_done_},
                                  {"training_seconds", training_seconds},
                                  {"history", history}};
  model::saveEncoder(path, *encoder_, config_.voxels, summary);
}

}  // namespace lightloc::train
