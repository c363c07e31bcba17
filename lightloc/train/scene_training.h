// Training LightLoc for one scene, end to end: training frames from a manifest, K-means labels,
// the frozen encoder's passes (SCG buffer + SCR descriptor cache), SCG (classifier) then SCR
// (regressor with RSD), a training checkpoint after every epoch (resume after a kill loses at
// most one epoch), a JSON log of the losses, and the model file written atomically at the end.
#pragma once

#include "lightloc/data/manifest.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/train/scg_trainer.h"
#include "lightloc/train/scr_trainer.h"
#include "lightloc/train/training_features.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <functional>
#include <string>

namespace lightloc::train {

struct SceneTrainingConfig {
  // The frozen encoder: an encoder file (`lightloc train-backbone`) or a model file; empty = a
  // freshly initialised encoder of `encoder_config` (tests, ablations).
  std::filesystem::path encoder_file;
  model::EncoderConfig encoder_config;
  // A fresh encoder's output is scaled, on up to this many training frames (0 = off), so that a
  // descriptor's RMS L2 norm is 1: the norm of the L2-normalised logits beside it in the
  // regressor's input, so neither part swamps the other. Encoders from files keep their scale.
  uint32_t calibration_frames = 0;
  uint32_t classes = 25;            // k1 K-means clusters
  std::optional<float> voxel_size;  // default: the manifest's
  bool flip_z = false;
  model::EncoderInput encoder_input = model::EncoderInput::kXyz;  // what the encoder reads per voxel
  bool class_guidance = true;                                     // false: the "w/o SCG" ablation
  // The regressor: the released MLP trained by SCR (+ RSD), or the scene memory built from the SCR
  // descriptor cache (no SCR steps; docs/training.md, "The scene memory").
  model::RegressorKind regressor = model::RegressorKind::kMlp;
  // The scene memory's stored dims: its descriptors' principal axes (0 = all channels, unprojected).
  uint64_t memory_dims = 0;
  // Cell size of the scene map the model carries for pose refinement (model::SceneMap); 0 = no
  // map. Not in the fingerprint: the map is rebuilt from the data at the end of every run.
  double map_voxel_m = 0.0;
  // Regressor output unit (ModelConfig::coordinate_scale); default: the RMS distance of the
  // training positions from their mean, rounded up to whole metres. 1 = metres as released.
  std::optional<float> coordinate_scale;
  ops::sparse::GlobalPoolMode pooling = ops::sparse::GlobalPoolMode::Average;
  FeatureConfig features;
  ScgConfig scg;
  // Hierarchical classification (paper Sec. 3.2): k2 sub-regions per level-1 region, learnt by a
  // level-2 head after SCG; 0 = off (the released model). When on, the level-1 labels are the
  // hierarchical clustering's (flat fine label / k2) and the model stores the k1 * k2 centres.
  uint32_t hierarchical_k2 = 0;
  uint64_t fine_hyper_hidden = 256;  // widths of the level-2 head (model::HierarchicalHeadConfig)
  uint64_t fine_hidden = 256;
  ScgConfig fine;  // its training recipe (the SCG one by default)
  ScrConfig scr;
  std::filesystem::path output;      // the model file
  std::filesystem::path checkpoint;  // default: output + ".ckpt"
  std::filesystem::path log;         // default: output + ".log.json"
  bool resume = true;                // continue from the checkpoint when one exists
  // The job SCR is split over (docs/scale-out.md; not in the fingerprint: any number of ranks may
  // resume a checkpoint). Every rank runs the other phases; rank 0 alone writes files.
  ScrParallel parallel;

  // The settings a checkpoint must agree with to be resumed (everything but paths and resume).
  nlohmann::json fingerprint() const;
};

// What training reports while it runs. Returning false from `epoch_done` stops training after
// that epoch's checkpoint (tests use it to simulate a kill).
struct TrainingEvents {
  std::function<void(const std::string& line)> message;
  // phase "encode" | "scg" | "fine" | "scr"; done/total in that phase's unit; loss may be NaN.
  std::function<void(const std::string& phase, uint64_t done, uint64_t total, double loss)> progress;
  std::function<bool(const std::string& phase, const nlohmann::json& epoch)> epoch_done;
};

// How training went; also the "training" block of the model file's metadata.
// clang-tidy 14 reports any struct with an nlohmann::json member (a one-member struct does too):
// NOLINTNEXTLINE(bugprone-exception-escape)
struct SceneTrainingSummary {
  bool finished = false;  // false when epoch_done stopped it
  double seconds = 0.0;   // this run's wall time
  nlohmann::json log;     // the JSON log (also written to config.log)
};

// Trains a scene. InputError for bad input (manifest, encoder file, a checkpoint made with other
// settings or a corrupt one: each names the file).
SceneTrainingSummary trainScene(rt::Context& context, const data::Manifest& manifest, SceneTrainingConfig config,
                                const TrainingEvents& events = {});

}  // namespace lightloc::train
