// The training checkpoint of a scene: the heads' weights, both optimizers' moments and step
// counts, the RSD state, the next epoch of each phase and the log so far, in one tensor file
// (docs/checkpoint.md) written atomically after every epoch.
#pragma once

#include "lightloc/model/lightloc_model.h"
#include "ops/adamw.h"
#include "ops/tensor/tensor_file.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>

namespace lightloc::train {

// Where training stands; the JSON parts are owned by their components (RSD, log).
struct TrainingProgress {
  uint32_t scg_next_epoch = 0;
  uint32_t scr_next_epoch = 0;
  uint64_t scg_steps = 0;
  uint64_t scr_steps = 0;
  nlohmann::json rsd_state;
  nlohmann::json log = nlohmann::json::object();
};

// A checkpoint read and checked against this run, not yet restored into a model.
struct CheckedCheckpoint {
  ops::TensorFile file;
  TrainingProgress progress;
};

// Writes the checkpoint atomically; `data` is the training data's fingerprint (data_fingerprint.h).
void saveTrainingCheckpoint(const std::filesystem::path& path, const nlohmann::json& fingerprint,
                            const nlohmann::json& data, model::LightLocModel& model, const ops::AdamW& scg_optimizer,
                            const ops::AdamW* scr_optimizer, const TrainingProgress& progress);

// Reads a checkpoint and checks its kind, version, settings, data and progress, before any heavy
// work (nullopt when the file does not exist). InputError naming the file when it is corrupt, of
// another kind, or made with other settings or on other data (saying what changed). Checkpoints
// written before the data fingerprint existed carry none and are resumed unchecked.
std::optional<CheckedCheckpoint> openTrainingCheckpoint(const std::filesystem::path& path,
                                                        const nlohmann::json& fingerprint, const nlohmann::json& data);

// Restores a checked checkpoint into `model` and the optimizers; InputError naming `path` for a
// missing or misshaped tensor.
void restoreTrainingCheckpoint(const CheckedCheckpoint& checkpoint, const std::filesystem::path& path,
                               model::LightLocModel& model, ops::AdamW& scg_optimizer, ops::AdamW* scr_optimizer);

}  // namespace lightloc::train
