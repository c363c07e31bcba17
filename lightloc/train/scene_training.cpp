// One scene's training pipeline: data, labels, encoder passes, SCG, SCR, checkpoints, log, model.
#include "lightloc/train/scene_training.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/output_files.h"
#include "lightloc/train/data_fingerprint.h"
#include "lightloc/train/fine_classification.h"
#include "lightloc/train/gradient_staging.h"
#include "lightloc/train/kmeans.h"
#include "lightloc/train/rsd.h"
#include "lightloc/train/scene_map_training.h"
#include "lightloc/train/scene_training_phases.h"
#include "lightloc/train/training_checkpoint.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>

namespace lightloc::train {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::filesystem::path withSuffix(const std::filesystem::path& p, const std::string& suffix) {
  return std::filesystem::path(p.string() + suffix);
}

nlohmann::json rsdJson(const RsdConfig& c) {
  return {{"enabled", c.enabled},
          {"prune_ratio", c.prune_ratio},
          {"start_ratio", c.start_ratio},
          {"window_ratio", c.window_ratio},
          {"stop_ratio", c.stop_ratio},
          {"reweight", c.reweight},
          {"second_stage", c.second_stage == RsdSecondStage::kReleased ? "released" : "intended"}};
}

// Checks (and clears of a killed run's temporaries) the model, checkpoint and log files before any
// work, filling in the default checkpoint and log names.
void prepareOutputs(SceneTrainingConfig& config, bool root, const std::function<void(const std::string&)>& say) {
  if (config.output.empty()) throw InputError("train: no output model file given");
  if (config.checkpoint.empty()) config.checkpoint = withSuffix(config.output, ".ckpt");
  if (config.log.empty()) config.log = withSuffix(config.output, ".log.json");
  for (const auto& [file, what] :
       {std::pair{config.output, "train: --out"}, std::pair{config.checkpoint, "train: checkpoint"},
        std::pair{config.log, "train: log"}}) {
    data::checkOutputFile(file, what);
    if (!root) continue;  // one rank clears: the others' files are its files
    for (const auto& stale : data::removeStaleTemporaries(file)) {
      say("Removed " + stale.string() + " (left by a killed run)");
    }
  }
  if (config.regressor == model::RegressorKind::kMlp) {
    RsdConfig rsd = config.scr.rsd;
    rsd.epochs = config.scr.epochs;
    validateRsdConfig(rsd);
  }
}

// What the epoch loops share: the progress a checkpoint saves (its log included), the checkpoint
// writer and the caller's events.
struct EpochLoop {
  TrainingProgress& progress;
  std::function<void()> checkpoint;
  const TrainingEvents& events;
};

// Runs SCG's remaining epochs with a checkpoint after each; false when epoch_done asked to stop.
bool runScgEpochs(ScgTrainer& scg, uint32_t epochs, EpochLoop& loop) {
  for (uint32_t e = loop.progress.scg_next_epoch; e < epochs; ++e) {
    const ScgEpoch r = scg.runEpoch(e, [&](uint64_t done, uint64_t total, double loss) {
      if (loop.events.progress) loop.events.progress("scg", e * total + done, epochs * total, loss);
    });
    const nlohmann::json line = {{"epoch", e},       {"loss", r.loss}, {"accuracy", r.accuracy},
                                 {"steps", r.steps}, {"lr", r.lr_end}, {"seconds", r.seconds}};
    loop.progress.log["scg"].push_back(line);
    loop.progress.scg_next_epoch = e + 1;
    loop.progress.scg_steps = scg.stepsDone();
    loop.checkpoint();
    if (loop.events.epoch_done && !loop.events.epoch_done("scg", line)) return false;
  }
  return true;
}

// Runs SCR's remaining epochs (MLP regressor) with a checkpoint after each; false when epoch_done
// asked to stop.
bool runScrEpochs(ScrTrainer& scr, uint32_t epochs, EpochLoop& loop,
                  const std::function<void(const std::string&)>& say) {
  scr.computeClassFeatures();
  const uint64_t total = scr.estimatedSteps(loop.progress.scr_next_epoch);
  uint64_t done = 0;
  for (uint32_t e = loop.progress.scr_next_epoch; e < epochs; ++e) {
    const ScrEpoch r = scr.runEpoch(e, [&](uint64_t, uint64_t, double loss) {
      ++done;
      if (loop.events.progress) loop.events.progress("scr", std::min(done, total), total, loss);
    });
    if (!r.rsd_message.empty()) say(r.rsd_message);
    nlohmann::json line = {{"epoch", e},           {"loss", r.loss},
                           {"frames", r.frames},   {"steps", r.steps},
                           {"rows", r.rows},       {"lr", r.lr_end},
                           {"seconds", r.seconds}, {"rows_per_second", r.rows / std::max(1e-9, r.seconds)},
                           {"rsd", r.rsd_message}};
    if (r.staging_seconds > 0.0 || r.reduce_seconds > 0.0) {  // split over ranks: rank 0's share of the time
      line["staging_seconds"] = r.staging_seconds;
      line["exchange_seconds"] = r.reduce_seconds;
    }
    loop.progress.log["scr"].push_back(line);
    loop.progress.scr_next_epoch = e + 1;
    loop.progress.scr_steps = scr.step().stepsDone();
    loop.progress.rsd_state = scr.rsd().state();
    loop.checkpoint();
    if (loop.events.epoch_done && !loop.events.epoch_done("scr", line)) return false;
  }
  return true;
}

}  // namespace

nlohmann::json SceneTrainingConfig::fingerprint() const {
  nlohmann::json j = {
      {"encoder_file", encoder_file.string()},
      {"encoder", model::encoderConfigToJson(encoder_config)},
      {"encoder_init", encoder_config.init == model::EncoderInit::kHeNormal ? "he" : "minkowski"},
      {"calibration_frames", calibration_frames},
      {"classes", classes},
      {"voxel_size", voxel_size ? nlohmann::json(*voxel_size) : nlohmann::json()},
      {"flip_z", flip_z},
      {"encoder_input", model::encoderInputName(encoder_input)},
      {"class_guidance", class_guidance},
      {"regressor", regressor == model::RegressorKind::kMemory ? "memory" : "mlp"},
      {"coordinate_scale", coordinate_scale ? nlohmann::json(*coordinate_scale) : nlohmann::json()},
      {"pooling", pooling == ops::sparse::GlobalPoolMode::Max ? "max" : "average"},
      {"features",
       {{"passes", features.passes},
        {"scr_passes", features.scr_passes},
        {"frames_per_batch", features.frames_per_batch},
        {"max_voxels_per_frame", features.max_voxels_per_frame},
        {"augment", features.augment.enabled},
        {"seed", features.seed}}},
      {"scg", {{"epochs", scg.epochs}, {"batch", scg.batch}, {"max_lr", scg.max_lr}, {"seed", scg.seed}}},
      {"scr",
       {{"epochs", scr.epochs},
        {"frames_per_step", scr.frames_per_step},
        {"voxels_per_frame", scr.voxels_per_frame},
        {"noise_sigma", scr.noise_sigma},
        {"max_lr", scr.max_lr},
        {"max_grad_norm", scr.max_grad_norm},
        {"rsd", rsdJson(scr.rsd)},
        {"seed", scr.seed}}}};
  // Non-default augmentation only, so checkpoints made before these keys existed still resume.
  const model::AugmentConfig released;
  if (features.augment.yaw_deg != released.yaw_deg) j["features"]["augment_yaw_deg"] = features.augment.yaw_deg;
  if (features.augment.yaw_probability != released.yaw_probability)
    j["features"]["augment_yaw_probability"] = features.augment.yaw_probability;
  if (memory_dims > 0) j["memory_dims"] = memory_dims;  // absent by default: older checkpoints still resume
  // Only hierarchical runs carry the key, so checkpoints of flat runs keep their fingerprint.
  if (hierarchical_k2 > 0) {
    j["hierarchy"] = {{"k2", hierarchical_k2}, {"hyper_hidden", fine_hyper_hidden},
                      {"hidden", fine_hidden}, {"epochs", fine.epochs},
                      {"batch", fine.batch},   {"max_lr", fine.max_lr},
                      {"seed", fine.seed}};
  }
  return j;
}

SceneTrainingSummary trainScene(rt::Context& context, const data::Manifest& manifest, SceneTrainingConfig config,
                                const TrainingEvents& events) {
  const auto start = Clock::now();
  auto say = [&](const std::string& line) {
    if (events.message) events.message(line);
  };
  parallel::Communicator* comm = config.parallel.comm;
  const bool root = !comm || comm->isRoot();
  prepareOutputs(config, root, say);  // everything checkable without the encoder is checked before its passes

  // Data and labels. Unusable frames are skipped now, before K-means and the mean see them.
  TrainingSet set = TrainingSet::fromManifest(manifest);
  FrameScreeningLimits screening;
  screening.voxel_size = config.voxel_size.value_or(static_cast<float>(manifest.voxel_size));
  screening.augment_shift_m = config.features.augment.enabled ? config.features.augment.shift_m : 0.0;
  set.skipUnusableFrames(screening, manifest.file.string() + ": train");
  if (!set.skipped.empty()) {
    say("Skipped " + std::to_string(set.skipped.size()) + " unusable training frame(s) of " +
        std::to_string(set.frames.size() + set.skipped.size()) + " (warnings above name them)");
  }
  const SceneClusters labels = clusterTrainingFrames(set, config, manifest.file.string());
  const Clustering& clusters = labels.clusters;
  const bool hierarchical = labels.hierarchical;
  say(labels.summary);

  // The model around the frozen encoder.
  const model::VoxelConfig voxels = sceneVoxelConfig(config, manifest.voxel_size);
  config.encoder_config = sceneEncoderConfig(config);

  // The checkpoint must be of these settings and this data; refused before any encoder pass.
  const nlohmann::json fingerprint = config.fingerprint();
  const nlohmann::json data_fingerprint = dataFingerprint(set.sequences);
  std::optional<CheckedCheckpoint> resumed;
  if (config.resume) resumed = openTrainingCheckpoint(config.checkpoint, fingerprint, data_fingerprint);
  if (resumed && !resumed->progress.rsd_state.is_null()) {
    RsdConfig rsd = config.scr.rsd;  // the sampler ScrTrainer builds, to check the saved state now
    rsd.epochs = config.scr.epochs;
    RsdSampler(rsd, std::vector<int>(clusters.labels.begin(), clusters.labels.end()), config.scr.seed + 8191)
        .restore(resumed->progress.rsd_state, config.checkpoint.string());
  }
  const model::ModelConfig mc = sceneModelConfig(config, config.encoder_config, voxels, set);
  config.features.coordinate_scale = mc.coordinate_scale;
  say("Regressor coordinate unit: " + std::to_string(mc.coordinate_scale) + " m");
  model::LightLocModel model(context, mc);
  const std::string initialised = initialiseSceneModel(context, model, config, set, voxels, labels);
  if (!initialised.empty()) say(initialised);

  // Encoder passes.
  config.features.pooling = config.pooling;
  say("Encoding " + std::to_string(set.frames.size()) + " frames x " + std::to_string(config.features.passes) +
      " augmented passes");
  TrainingFeatures features = encodeTrainingFeatures(context, model.encoder(), set, voxels, config.features,
                                                     [&](uint64_t done, uint64_t total) {
                                                       if (events.progress)
                                                         events.progress("encode", done, total, std::nan(""));
                                                     });
  std::vector<int32_t> buffer_labels(features.pooled_frame.size());
  for (size_t i = 0; i < buffer_labels.size(); ++i) buffer_labels[i] = clusters.labels[features.pooled_frame[i]];
  const std::vector<int32_t> frame_labels(clusters.labels.begin(), clusters.labels.end());

  ScgTrainer scg(context, model.classifier(), *features.pooled, buffer_labels, config.scg);
  ScrTrainer scr(context, model, features, frame_labels, config.scr, config.parallel);

  // Resume.
  TrainingProgress progress;
  if (resumed) {
    restoreTrainingCheckpoint(*resumed, config.checkpoint, model, scg.optimizer(), &scr.step().optimizer());
    progress = std::move(resumed->progress);
    resumed.reset();
    scg.setStepsDone(progress.scg_steps);
    scr.step().setStepsDone(progress.scr_steps);
    if (!progress.rsd_state.is_null()) scr.rsd().restore(progress.rsd_state, config.checkpoint.string());
    say("Resuming from " + config.checkpoint.string() + ": SCG epoch " + std::to_string(progress.scg_next_epoch) +
        ", SCR epoch " + std::to_string(progress.scr_next_epoch));
  }
  nlohmann::json& log = progress.log;
  if (!log.contains("scene")) {
    log["scene"] = manifest.name;
    log["manifest"] = manifest.file.string();
    log["frames"] = set.frames.size();
    log["skipped_frames"] = skippedFramesJson(set.skipped);
    log["settings"] = fingerprint;
    log["scg"] = nlohmann::json::array();
    log["scr"] = nlohmann::json::array();
  }
  log["encode"] = {{"frames", features.encoded_frames},
                   {"seconds", features.seconds},
                   {"frames_per_second", features.encoded_frames / std::max(1e-9, features.seconds)},
                   {"cached_voxels", features.descriptors->rows()}};
  auto checkpoint = [&]() {
    if (!root) return;  // one writer per job
    saveTrainingCheckpoint(config.checkpoint, fingerprint, data_fingerprint, model, scg.optimizer(),
                           &scr.step().optimizer(), progress);
    writeFileAtomically(config.log, log.dump(2) + "\n");
  };
  SceneTrainingSummary summary;

  EpochLoop loop{progress, checkpoint, events};
  auto stopped = [&]() {
    summary.seconds = secondsSince(start);
    summary.log = log;
    return summary;
  };

  // SCG.
  if (config.class_guidance && !runScgEpochs(scg, config.scg.epochs, loop)) return stopped();

  // Part 2 of the hierarchical classification: once, after the whole of SCG (a resumed run whose
  // log has it finds the trained head in the checkpoint).
  if (hierarchical && !log.contains("fine")) {
    std::vector<int32_t> level2(features.pooled_frame.size());
    for (size_t i = 0; i < level2.size(); ++i) level2[i] = labels.fine.level2_labels[features.pooled_frame[i]];
    const FineTrainingResult r =
        trainFineClassifier(context, model.classifier(), model.fineClassifier(), *features.pooled, std::move(level2),
                            config.fine, [&](uint64_t done, uint64_t total, double loss) {
                              if (events.progress) events.progress("fine", done, total, loss);
                            });
    log["fine"] = {{"epochs", r.epochs}, {"seconds", r.seconds}, {"accuracy", r.final_accuracy}};
    say("Level-2 classifier: " + std::to_string(config.fine.epochs) + " epochs in " + std::to_string(r.seconds) +
        " s, accuracy " + std::to_string(r.final_accuracy));
    checkpoint();
  }

  if (comm && comm->size() > 1) {
    // Every rank trained the classifiers alike; rank 0's are the model's on every rank.
    broadcastParameters(*comm, ops::parameters(model.classifier()));
    if (hierarchical) broadcastParameters(*comm, ops::parameters(model.fineClassifier()));
  }

  if (config.regressor == model::RegressorKind::kMemory) {
    // The scene memory: the cached descriptors with their targets (in metres) and frames' classes.
    log["memory"] =
        buildSceneMemory(model, features, cachedRowClasses(features, labels, config.class_guidance), config);
    say("Scene memory: " + std::to_string(model.memory.rows()) + " voxels of " + std::to_string(set.frames.size()) +
        " frames x " + std::to_string(config.features.scr_passes) + " passes, " + std::to_string(model.memory.dims()) +
        " dims");
  }

  if (config.map_voxel_m > 0) {
    // The surfaces for pose refinement; built again on a resumed run (cheap beside the passes).
    const auto start_map = std::chrono::steady_clock::now();
    model.map = buildSceneMap(set, voxels, config.map_voxel_m, [&](uint64_t done, uint64_t total) {
      if (events.progress) events.progress("map", done, total, std::nan(""));
    });
    const double map_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_map).count();
    log["map"] = {{"points", model.map.size()}, {"voxel_m", config.map_voxel_m}, {"seconds", map_seconds}};
    say("Scene map: " + std::to_string(model.map.size()) + " cells of " + std::to_string(config.map_voxel_m) + " m");
  }

  // SCR (the MLP regressor only).
  if (config.regressor == model::RegressorKind::kMlp && !runScrEpochs(scr, config.scr.epochs, loop, say)) {
    return stopped();
  }

  const double seconds = secondsSince(start);
  log["seconds_last_run"] = seconds;
  if (root) {
    model.save(config.output, log);
    writeFileAtomically(config.log, log.dump(2) + "\n");
    std::filesystem::remove(config.checkpoint);  // training is complete: the model file holds it all
  }
  summary.finished = true;
  summary.seconds = seconds;
  summary.log = log;
  return summary;
}

}  // namespace lightloc::train
