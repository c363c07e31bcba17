// Training checkpoints on the tensor file format.
#include "lightloc/train/training_checkpoint.h"

#include "base/error.h"
#include "lightloc/model/model_file_checks.h"
#include "lightloc/train/data_fingerprint.h"
#include "ops/nn/module.h"
#include "ops/tensor/tensor_file.h"

namespace lightloc::train {

namespace {

constexpr int kVersion = 2;  // 2: the regression head's optimizer moments are one flat arena tensor

void appendMoments(ops::TensorFile& file, const ops::AdamW& optimizer, const std::string& prefix) {
  for (size_t i = 0; i < optimizer.firstMoments().size(); ++i) {
    file.tensors.push_back(ops::toHost(optimizer.firstMoments()[i], prefix + ".m." + std::to_string(i)));
    file.tensors.push_back(ops::toHost(optimizer.secondMoments()[i], prefix + ".v." + std::to_string(i)));
  }
}

void loadMoments(const ops::TensorFile& file, ops::AdamW& optimizer, const std::string& prefix,
                 const std::string& source) {
  for (size_t i = 0; i < optimizer.firstMoments().size(); ++i) {
    ops::Tensor m = optimizer.firstMoments()[i];  // shares the optimizer's buffer
    ops::Tensor v = optimizer.secondMoments()[i];
    ops::toDevice(file.get(prefix + ".m." + std::to_string(i), source), m, source);
    ops::toDevice(file.get(prefix + ".v." + std::to_string(i), source), v, source);
  }
}

}  // namespace

void saveTrainingCheckpoint(const std::filesystem::path& path, const nlohmann::json& fingerprint,
                            const nlohmann::json& data, model::LightLocModel& model, const ops::AdamW& scg_optimizer,
                            const ops::AdamW* scr_optimizer, const TrainingProgress& progress) {
  ops::TensorFile file;
  file.metadata = {{"kind", "lightloc-training-checkpoint"},
                   {"version", kVersion},
                   {"fingerprint", fingerprint},
                   {"data", data},
                   {"scg_next_epoch", progress.scg_next_epoch},
                   {"scr_next_epoch", progress.scr_next_epoch},
                   {"scg_steps", progress.scg_steps},
                   {"scr_steps", progress.scr_steps},
                   {"rsd_state", progress.rsd_state},
                   {"log", progress.log}};
  ops::appendModuleTensors(file, model.classifier(), "cls_heads.");
  ops::appendModuleTensors(file, model.regressor(), "reg_heads.");
  if (model.hierarchical()) ops::appendModuleTensors(file, model.fineClassifier(), "cls2_heads.");
  appendMoments(file, scg_optimizer, "scg.adamw");
  if (scr_optimizer) appendMoments(file, *scr_optimizer, "scr.adamw");
  ops::writeTensorFile(path, file);
}

std::optional<CheckedCheckpoint> openTrainingCheckpoint(const std::filesystem::path& path,
                                                        const nlohmann::json& fingerprint, const nlohmann::json& data) {
  if (!std::filesystem::exists(path)) return std::nullopt;
  const std::string source = path.string();
  if (!std::filesystem::is_regular_file(path)) throw InputError(source + ": the checkpoint is not a regular file");
  CheckedCheckpoint checked{ops::readTensorFile(path), {}};
  const nlohmann::json& meta = checked.file.metadata;
  if (!meta.is_object() || meta.value("kind", "") != "lightloc-training-checkpoint" ||
      meta.value("version", 0) != kVersion) {
    throw InputError(source + ": not a LightLoc training checkpoint of version " + std::to_string(kVersion));
  }
  // A key this version never writes means another writer: refuse rather than half-understand it.
  model::refuseUnknownKeys(meta,
                           {"kind", "version", "fingerprint", "data", "scg_next_epoch", "scr_next_epoch", "scg_steps",
                            "scr_steps", "rsd_state", "log"},
                           source + ": checkpoint metadata");
  if (meta.value("fingerprint", nlohmann::json()) != fingerprint) {
    throw InputError(source +
                     ": the checkpoint was made with other training settings; remove it or train with "
                     "--restart to start over");
  }
  if (meta.contains("data")) {
    const std::string change = describeDataChange(meta.at("data"), data);
    if (!change.empty()) {
      throw InputError(source + ": the checkpoint was made on other training data (" + change +
                       "); remove it or train with --restart to start over");
    }
  }
  TrainingProgress& p = checked.progress;
  try {
    p.scg_next_epoch = meta.at("scg_next_epoch").get<uint32_t>();
    p.scr_next_epoch = meta.at("scr_next_epoch").get<uint32_t>();
    p.scg_steps = meta.at("scg_steps").get<uint64_t>();
    p.scr_steps = meta.at("scr_steps").get<uint64_t>();
    p.rsd_state = meta.at("rsd_state");
    p.log = meta.at("log");
  } catch (const nlohmann::json::exception& e) {
    throw InputError(source + ": bad training progress in the checkpoint metadata (" + std::string(e.what()) + ")");
  }
  if (!p.log.is_object()) throw InputError(source + ": metadata.log: must be a JSON object");
  return checked;
}

void restoreTrainingCheckpoint(const CheckedCheckpoint& checkpoint, const std::filesystem::path& path,
                               model::LightLocModel& model, ops::AdamW& scg_optimizer, ops::AdamW* scr_optimizer) {
  const ops::TensorFile& file = checkpoint.file;
  const std::string source = path.string();
  ops::loadModuleTensors(file, model.classifier(), "cls_heads.", source);
  ops::loadModuleTensors(file, model.regressor(), "reg_heads.", source);
  // The level-2 head is saved once its stage has run (the log then has "fine").
  if (model.hierarchical() && checkpoint.progress.log.contains("fine")) {
    ops::loadModuleTensors(file, model.fineClassifier(), "cls2_heads.", source);
  }
  loadMoments(file, scg_optimizer, "scg.adamw", source);
  if (scr_optimizer) loadMoments(file, *scr_optimizer, "scr.adamw", source);
}

}  // namespace lightloc::train
