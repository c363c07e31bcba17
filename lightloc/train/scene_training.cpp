// One scene's training pipeline: data, labels, encoder passes, SCG, SCR, checkpoints, log, model.
#include "lightloc/train/scene_training.h"

#include "lightloc/data/atomic_write.h"
#include "lightloc/data/output_files.h"
#include "lightloc/train/data_fingerprint.h"
#include "lightloc/train/scene_map_training.h"
#include "lightloc/train/fine_classification.h"
#include "lightloc/train/kmeans.h"
#include "lightloc/train/rsd.h"
#include "lightloc/train/training_checkpoint.h"
#include "runtime/error.h"

#include <chrono>
#include <cmath>
#include <cstdio>

namespace lightloc::train {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::filesystem::path withSuffix(const std::filesystem::path& p, const std::string& suffix) {
  return std::filesystem::path(p.string() + suffix);
}

nlohmann::json rsdJson(const RsdConfig& c) {
  return {{"enabled", c.enabled},          {"prune_ratio", c.prune_ratio}, {"start_ratio", c.start_ratio},
          {"window_ratio", c.window_ratio}, {"stop_ratio", c.stop_ratio},   {"reweight", c.reweight},
          {"second_stage", c.second_stage == RsdSecondStage::kReleased ? "released" : "intended"}};
}

}  // namespace

nlohmann::json SceneTrainingConfig::fingerprint() const {
  nlohmann::json j = {{"encoder_file", encoder_file.string()},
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
    j["hierarchy"] = {{"k2", hierarchical_k2},
                      {"hyper_hidden", fine_hyper_hidden},
                      {"hidden", fine_hidden},
                      {"epochs", fine.epochs},
                      {"batch", fine.batch},
                      {"max_lr", fine.max_lr},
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
  if (config.output.empty()) throw InputError("train: no output model file given");
  if (config.checkpoint.empty()) config.checkpoint = withSuffix(config.output, ".ckpt");
  if (config.log.empty()) config.log = withSuffix(config.output, ".log.json");
  // Everything that can be checked without the encoder is checked now, not after its passes.
  for (const auto& [file, what] : {std::pair{config.output, "train: --out"},
                                   std::pair{config.checkpoint, "train: checkpoint"},
                                   std::pair{config.log, "train: log"}}) {
    data::checkOutputFile(file, what);
    for (const auto& stale : data::removeStaleTemporaries(file)) {
      say("Removed " + stale.string() + " (left by a killed run)");
    }
  }
  if (config.regressor == model::RegressorKind::kMlp) {
    RsdConfig rsd = config.scr.rsd;
    rsd.epochs = config.scr.epochs;
    validateRsdConfig(rsd);
  }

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
  if (set.frames.size() < config.classes) {
    throw InputError(manifest.file.string() + ": " + std::to_string(set.frames.size()) + " training frames for " +
                     std::to_string(config.classes) + " classes; use fewer classes (--classes)");
  }
  KMeansOptions km;
  km.seed = 0;
  km.what = manifest.file.string() + " training positions";
  const bool hierarchical = config.hierarchical_k2 > 0;
  if (hierarchical && !config.class_guidance) {
    throw InputError("train: hierarchical classification needs the level-1 classifier (class guidance on)");
  }
  Clustering clusters;
  HierarchicalClustering fine_clusters;
  if (hierarchical) {
    fine_clusters = kmeansHierarchical(set.positions(), static_cast<int>(config.classes),
                                       static_cast<int>(config.hierarchical_k2), km);
    clusters.centres = fine_clusters.level1_centres;
    clusters.labels = fine_clusters.level1_labels;
    say("Hierarchical K-means: " + std::to_string(config.classes) + " x " + std::to_string(config.hierarchical_k2) +
        " clusters of " + std::to_string(set.frames.size()) + " training frames");
  } else {
    clusters = kmeans(set.positions(), static_cast<int>(config.classes), km);
    say("K-means: " + std::to_string(config.classes) + " clusters of " + std::to_string(set.frames.size()) +
        " training frames");
  }

  // The model around the frozen encoder.
  model::VoxelConfig voxels;
  voxels.voxel_size = config.voxel_size.value_or(static_cast<float>(manifest.voxel_size));
  voxels.flip_z = config.flip_z;
  voxels.input = config.encoder_input;
  if (!config.encoder_file.empty() && model::readEncoderInfo(config.encoder_file).voxels.input != voxels.input) {
    throw InputError(config.encoder_file.string() + ": the encoder was made for input '" +
                     model::encoderInputName(model::readEncoderInfo(config.encoder_file).voxels.input) +
                     "', not '" + model::encoderInputName(voxels.input) + "' (--encoder-input)");
  }
  model::EncoderConfig encoder_config = config.encoder_config;
  if (!config.encoder_file.empty()) encoder_config = model::readEncoderInfo(config.encoder_file).config;
  config.encoder_config = encoder_config;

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
  model::ModelConfig mc = model::ModelConfig::released(encoder_config, config.classes);
  mc.voxels = voxels;
  mc.pooling = config.pooling;
  mc.class_guidance = config.class_guidance;
  mc.regressor_kind = config.regressor;
  if (hierarchical) {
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
  } else {
    double sq = 0.0;
    for (const Eigen::Vector3d& p : set.positions()) sq += p.squaredNorm();
    mc.coordinate_scale = static_cast<float>(std::max(1.0, std::ceil(std::sqrt(sq / set.frames.size()))));
  }
  config.features.coordinate_scale = mc.coordinate_scale;
  say("Regressor coordinate unit: " + std::to_string(mc.coordinate_scale) + " m");
  model::LightLocModel model(context, mc);
  if (!config.encoder_file.empty()) model::loadEncoderWeights(config.encoder_file, model.encoder());
  if (config.encoder_file.empty() && config.calibration_frames > 0) {
    const double rms = encoderOutputRms(context, model.encoder(), set, voxels, config.calibration_frames);
    const double norm = rms * std::sqrt(double(model.encoder().outChannels()));
    if (norm > 0.0) model.encoder().scaleOutput(static_cast<float>(1.0 / norm));
    char text[112];
    std::snprintf(text, sizeof text, "Fresh encoder: descriptor RMS norm %.3g on %u frames, scaled to 1", norm,
                  std::min<uint32_t>(config.calibration_frames, static_cast<uint32_t>(set.frames.size())));
    say(text);
  }
  model.mean = set.mean;
  for (uint32_t c = 0; c < config.classes; ++c) model.centres[c] = clusters.centres.row(c).transpose();
  if (hierarchical) {
    for (size_t c = 0; c < model.fine_centres.size(); ++c) model.fine_centres[c] = fine_clusters.centres.row(c).transpose();
  }

  // Encoder passes.
  config.features.pooling = config.pooling;
  say("Encoding " + std::to_string(set.frames.size()) + " frames x " + std::to_string(config.features.passes) +
      " augmented passes");
  TrainingFeatures features = encodeTrainingFeatures(
      context, model.encoder(), set, voxels, config.features, [&](uint64_t done, uint64_t total) {
        if (events.progress) events.progress("encode", done, total, std::nan(""));
      });
  std::vector<int32_t> buffer_labels(features.pooled_frame.size());
  for (size_t i = 0; i < buffer_labels.size(); ++i) buffer_labels[i] = clusters.labels[features.pooled_frame[i]];
  const std::vector<int32_t> frame_labels(clusters.labels.begin(), clusters.labels.end());

  ScgTrainer scg(context, model.classifier(), *features.pooled, buffer_labels, config.scg);
  ScrTrainer scr(context, model, features, frame_labels, config.scr);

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
    saveTrainingCheckpoint(config.checkpoint, fingerprint, data_fingerprint, model, scg.optimizer(),
                           &scr.step().optimizer(), progress);
    data::writeFileAtomically(config.log, log.dump(2) + "\n");
  };
  SceneTrainingSummary summary;

  // SCG.
  if (config.class_guidance) {
    for (uint32_t e = progress.scg_next_epoch; e < config.scg.epochs; ++e) {
      const ScgEpoch r = scg.runEpoch(e, [&](uint64_t done, uint64_t total, double loss) {
        if (events.progress) events.progress("scg", e * total + done, config.scg.epochs * total, loss);
      });
      const nlohmann::json line = {{"epoch", e},          {"loss", r.loss}, {"accuracy", r.accuracy},
                                   {"steps", r.steps},    {"lr", r.lr_end}, {"seconds", r.seconds}};
      log["scg"].push_back(line);
      progress.scg_next_epoch = e + 1;
      progress.scg_steps = scg.stepsDone();
      checkpoint();
      if (events.epoch_done && !events.epoch_done("scg", line)) {
        summary.seconds = secondsSince(start);
        summary.log = log;
        return summary;
      }
    }
  }

  // Part 2 of the hierarchical classification: once, after the whole of SCG (a resumed run whose
  // log has it finds the trained head in the checkpoint).
  if (hierarchical && !log.contains("fine")) {
    std::vector<int32_t> level2(features.pooled_frame.size());
    for (size_t i = 0; i < level2.size(); ++i) level2[i] = fine_clusters.level2_labels[features.pooled_frame[i]];
    const FineTrainingResult r = trainFineClassifier(
        context, model.classifier(), model.fineClassifier(), *features.pooled, std::move(level2), config.fine,
        [&](uint64_t done, uint64_t total, double loss) {
          if (events.progress) events.progress("fine", done, total, loss);
        });
    log["fine"] = {{"epochs", r.epochs}, {"seconds", r.seconds}, {"accuracy", r.final_accuracy}};
    say("Level-2 classifier: " + std::to_string(config.fine.epochs) + " epochs in " + std::to_string(r.seconds) +
        " s, accuracy " + std::to_string(r.final_accuracy));
    checkpoint();
  }

  if (config.regressor == model::RegressorKind::kMemory) {
    // The scene memory: the cached descriptors with their targets (in metres) and frames' classes.
    const auto start_memory = std::chrono::steady_clock::now();
    const std::vector<float> descriptors = features.descriptors->download();
    std::vector<float> coordinates = features.targets->download();
    for (float& v : coordinates) v *= mc.coordinate_scale;
    std::vector<uint32_t> row_class(features.descriptors->rows(), 0);
    for (const CachedFrame& entry : features.cached) {
      const auto cls = static_cast<uint32_t>(config.class_guidance ? clusters.labels[entry.frame] : 0);
      for (uint64_t r = 0; r < entry.rows; ++r) row_class[entry.first_row + r] = cls;
    }
    model.memory = model::SceneMemory::build(model.encoder().outChannels(), config.classes, descriptors, coordinates,
                                             row_class, config.memory_dims);
    const double memory_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_memory).count();
    log["memory"] = {{"rows", model.memory.rows()}, {"dims", model.memory.dims()}, {"seconds", memory_seconds}};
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
  if (config.regressor == model::RegressorKind::kMlp) scr.computeClassFeatures();
  const uint64_t scr_total = scr.estimatedSteps(progress.scr_next_epoch);
  uint64_t scr_done = 0;
  for (uint32_t e = progress.scr_next_epoch; config.regressor == model::RegressorKind::kMlp && e < config.scr.epochs;
       ++e) {
    const ScrEpoch r = scr.runEpoch(e, [&](uint64_t, uint64_t, double loss) {
      ++scr_done;
      if (events.progress) events.progress("scr", std::min(scr_done, scr_total), scr_total, loss);
    });
    if (!r.rsd_message.empty()) say(r.rsd_message);
    const nlohmann::json line = {{"epoch", e},
                                 {"loss", r.loss},
                                 {"frames", r.frames},
                                 {"steps", r.steps},
                                 {"rows", r.rows},
                                 {"lr", r.lr_end},
                                 {"seconds", r.seconds},
                                 {"rows_per_second", r.rows / std::max(1e-9, r.seconds)},
                                 {"rsd", r.rsd_message}};
    log["scr"].push_back(line);
    progress.scr_next_epoch = e + 1;
    progress.scr_steps = scr.step().stepsDone();
    progress.rsd_state = scr.rsd().state();
    checkpoint();
    if (events.epoch_done && !events.epoch_done("scr", line)) {
      summary.seconds = secondsSince(start);
      summary.log = log;
      return summary;
    }
  }

  const double seconds = secondsSince(start);
  log["seconds_last_run"] = seconds;
  model.save(config.output, log);
  data::writeFileAtomically(config.log, log.dump(2) + "\n");
  std::filesystem::remove(config.checkpoint);  // training is complete: the model file holds it all
  summary.finished = true;
  summary.seconds = seconds;
  summary.log = log;
  return summary;
}

}  // namespace lightloc::train
