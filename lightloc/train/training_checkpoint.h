// The training checkpoint of a scene: the heads' weights, both optimizers' moments and step
// counts, the RSD state, the next epoch of each phase and the log so far, in one tensor file
// (docs/checkpoint.md) written atomically after every epoch.
#pragma once

#include "lightloc/model/lightloc_model.h"
#include "ops/adamw.h"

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

// Writes the checkpoint atomically.
void saveTrainingCheckpoint(const std::filesystem::path& path, const nlohmann::json& fingerprint,
                            model::LightLocModel& model, const ops::AdamW& scg_optimizer,
                            const ops::AdamW* scr_optimizer, const TrainingProgress& progress);

// Reads a checkpoint into `model` and the optimizers and returns the progress; nullopt when the
// file does not exist. InputError naming the file when it is corrupt, of another kind, or was
// made with another fingerprint.
std::optional<TrainingProgress> loadTrainingCheckpoint(const std::filesystem::path& path,
                                                       const nlohmann::json& fingerprint, model::LightLocModel& model,
                                                       ops::AdamW& scg_optimizer, ops::AdamW* scr_optimizer);

}  // namespace lightloc::train
