// `lightloc train`: trains LightLoc's heads for one scene (SCG then SCR with RSD) on a frozen,
// scene-agnostic encoder and writes the model file (see docs/training.md).
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/output_files.h"
#include "lightloc/train/scene_training.h"
#include "runtime/context.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"
#include "tools/lightloc/rank_job.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace lightloc::cli {

namespace {

struct TrainArgs {
  std::string manifest;
  std::string out;
  std::string encoder;
  bool random_encoder = false;
  std::string encoder_init = "minkowski";
  std::string encoder_input = "xyz";
  std::string regressor = "mlp";
  std::vector<uint32_t> widths;
  train::SceneTrainingConfig config;
  std::optional<float> voxel_size;
  std::string pooling = "average";
  bool no_scg = false;
  bool no_rsd = false;
  std::string second_stage = "intended";
  bool restart = false;
  bool deterministic_reduce = false;
};

// The encoder shipped with the repository (docs/pretraining.md).
std::filesystem::path shippedEncoder() {
  return std::filesystem::path(LIGHTLOC_DATA_DIR) / "encoders" / "demo-encoder.llt";
}

std::string lossText(double loss) {
  if (std::isnan(loss)) return "";
  char text[48];
  std::snprintf(text, sizeof text, "loss %.4f", loss);
  return text;
}

int runTrain(TrainArgs& args) {
  const data::Manifest manifest = data::readManifest(args.manifest);
  train::SceneTrainingConfig& config = args.config;
  config.output = args.out;
  // Create the output folder now: finding it missing after minutes of encoder passes is no help.
  data::createOutputFolder(std::filesystem::absolute(args.out).parent_path(), "--out");
  config.voxel_size = args.voxel_size;
  config.resume = !args.restart;
  config.class_guidance = !args.no_scg;
  config.regressor = args.regressor == "memory" ? model::RegressorKind::kMemory : model::RegressorKind::kMlp;
  config.scr.rsd.enabled = !args.no_rsd;
  config.scr.rsd.second_stage =
      args.second_stage == "released" ? train::RsdSecondStage::kReleased : train::RsdSecondStage::kIntended;
  config.pooling = args.pooling == "max" ? ops::sparse::GlobalPoolMode::Max : ops::sparse::GlobalPoolMode::Average;
  config.encoder_input = model::parseEncoderInput(args.encoder_input, "--encoder-input");
  if (args.random_encoder) {
    config.encoder_config.init =
        args.encoder_init == "he" ? model::EncoderInit::kHeNormal : model::EncoderInit::kMinkowski;
    if (!args.widths.empty()) {
      if (args.widths.size() != config.encoder_config.conv_planes.size()) {
        throw InputError("--widths needs " + std::to_string(config.encoder_config.conv_planes.size()) + " numbers");
      }
      std::copy(args.widths.begin(), args.widths.end(), config.encoder_config.conv_planes.begin());
    }
  } else {
    if (args.encoder.empty()) {
      throw InputError("train: choose the frozen encoder: --encoder FILE (an encoder or model file, e.g. " +
                       shippedEncoder().string() + ") or --random-encoder");
    }
    config.encoder_file = args.encoder;
    if (!std::filesystem::exists(config.encoder_file)) {
      throw InputError(config.encoder_file.string() +
                       ": encoder file not found (train one with `lightloc train-backbone`, or pass --random-encoder)");
    }
  }
  RankJob job = openRankJob("train");
  config.parallel.comm = job.comm;
  config.parallel.deterministic_reduce = args.deterministic_reduce;
  if (job.root) {
    std::fprintf(stderr, "train: scene %s on %s, %u classes, SCG %s, RSD %s%s\n", manifest.name.c_str(),
                 job.context->description().name.c_str(), config.classes, config.class_guidance ? "on" : "off",
                 config.scr.rsd.enabled ? "on" : "off",
                 job.comm->size() > 1 ? (", SCR over " + std::to_string(job.comm->size()) + " ranks").c_str() : "");
  }

  const auto start = std::chrono::steady_clock::now();
  std::unique_ptr<ProgressBar> bar;
  std::string bar_phase;
  std::chrono::steady_clock::time_point phase_start;
  train::TrainingEvents events;
  events.message = [&](const std::string& line) {
    if (job.root) std::fprintf(stderr, "%s\n", line.c_str());
  };
  events.progress = [&](const std::string& phase, uint64_t done, uint64_t total, double loss) {
    if (!job.root) return;  // one progress bar per job
    if (!bar || phase != bar_phase) {
      const char* unit = phase == "encode" || phase == "map" ? "frames" : "steps";
      bar = std::make_unique<ProgressBar>(phase, total, unit);
      bar_phase = phase;
      phase_start = std::chrono::steady_clock::now();
    }
    bar->update(done, std::chrono::duration<double>(std::chrono::steady_clock::now() - phase_start).count(),
                lossText(loss));
  };
  events.epoch_done = [&](const std::string& phase, const nlohmann::json& e) {
    (void)phase;
    (void)e;
    return true;
  };
  const train::SceneTrainingSummary summary = train::trainScene(*job.context, manifest, config, events);
  if (bar) bar.reset();
  if (!job.root) return 0;
  const nlohmann::json& log = summary.log;
  double scg_s = 0, scr_s = 0;
  for (const auto& e : log["scg"]) scg_s += e.value("seconds", 0.0);
  for (const auto& e : log["scr"]) scr_s += e.value("seconds", 0.0);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("trained %s in %.1f s: encoder passes %.1f s (%.1f frames/s), SCG %.1f s, SCR %.1f s\n",
              manifest.name.c_str(), total, log["encode"].value("seconds", 0.0),
              log["encode"].value("frames_per_second", 0.0), scg_s, scr_s);
  if (log.contains("skipped_frames") && !log["skipped_frames"].empty()) {
    std::printf("skipped %zu unusable training frame(s) (named in the log's skipped_frames)\n",
                log["skipped_frames"].size());
  }
  if (!log["scg"].empty()) {
    std::printf("SCG: final loss %.4f, accuracy %.1f %%\n", log["scg"].back().value("loss", 0.0),
                100.0 * log["scg"].back().value("accuracy", 0.0));
  }
  if (!log["scr"].empty()) std::printf("SCR: final L1 %.3f m\n", log["scr"].back().value("loss", 0.0));
  if (log.contains("map")) {
    std::printf("scene map: %llu cells of %.2f m (built in %.1f s)\n",
                static_cast<unsigned long long>(log["map"].value("points", uint64_t{0})),
                log["map"].value("voxel_m", 0.0), log["map"].value("seconds", 0.0));
  }
  if (log.contains("memory")) {
    std::printf("scene memory: %llu voxels (built in %.1f s)\n",
                static_cast<unsigned long long>(log["memory"].value("rows", uint64_t{0})),
                log["memory"].value("seconds", 0.0));
  }
  std::printf("model: %s\nlog:   %s\n", config.output.string().c_str(),
              (config.log.empty() ? config.output.string() + ".log.json" : config.log.string()).c_str());
  return 0;
}

std::function<int()> setupTrain(CLI::App& app) {
  app.description("Train LightLoc's heads for one scene (SCG, then SCR with RSD) on a frozen encoder");
  auto args = std::make_shared<TrainArgs>();
  train::SceneTrainingConfig& c = args->config;
  c.map_voxel_m = 0.5;  // the command stores a map by default; the library leaves it to the caller
  app.add_option("--manifest", args->manifest, "Dataset manifest (its train sequences are used)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", args->out, "Model file to write")->required();
  CLI::Option* encoder_opt = app.add_option(
      "--encoder", args->encoder, "Frozen encoder: an encoder or model file (e.g. data/encoders/demo-encoder.llt)");
  app.add_flag("--random-encoder", args->random_encoder, "Use a freshly initialised (seeded) encoder instead of a file")
      ->excludes(encoder_opt);
  app.add_option("--widths", args->widths, "With --random-encoder: the 9 encoder widths")->delimiter(',');
  app.add_option("--encoder-init", args->encoder_init,
                 "With --random-encoder: he (features that depend on the input) or minkowski (as released)")
      ->capture_default_str()
      ->check(CLI::IsMember({"he", "minkowski"}));
  app.add_option("--encoder-input", args->encoder_input,
                 "What the encoder reads per voxel: xyz (released), occupancy, height (docs/training.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"xyz", "occupancy", "height"}));
  app.add_option("--regressor", args->regressor,
                 "mlp: the released regression head trained by SCR; memory: the scene memory (nearest stored "
                 "descriptor of the predicted class, no SCR steps; --cache-voxels per frame and pass are stored)")
      ->capture_default_str()
      ->check(CLI::IsMember({"mlp", "memory"}));
  app.add_option("--memory-dims", c.memory_dims,
                 "With --regressor memory: store the descriptors on this many principal axes (PCA), a search that "
                 "costs dims/channels as much (0 = all channels)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 16));
  app.add_option("--calibration-frames", c.calibration_frames,
                 "With --random-encoder: frames on which its descriptors are scaled to unit RMS norm (0 = off)")
      ->capture_default_str();
  app.add_option("--classes", c.classes, "K-means clusters k1 (25 for Oxford-like, 100 for NCLT-like)")
      ->capture_default_str()
      ->check(CLI::Range(2, 100000));
  app.add_option("--fine-classes", c.hierarchical_k2,
                 "Hierarchical classifier (for `lightloc fuse`): k2 fine clusters inside each of the k1; 0 = off")
      ->capture_default_str()
      ->check(CLI::Range(0, 100000));
  app.add_option("--voxel-size", args->voxel_size, "Voxel size in metres (default: the manifest's)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--flip-z", c.flip_z, "Negate z before voxelising (released Oxford/NCLT models)");
  app.add_option("--pooling", args->pooling, "Global pooling before the classifier")
      ->capture_default_str()
      ->check(CLI::IsMember({"average", "max"}));
  app.add_option("--coordinate-scale", c.coordinate_scale,
                 "Regressor output unit in metres (default: the RMS spread of the training positions; 1 = released)")
      ->check(CLI::PositiveNumber);
  app.add_flag("--no-scg", args->no_scg, "Ablation: no sample classification guidance");
  app.add_flag("--no-rsd", args->no_rsd, "Ablation: no redundant sample downsampling");
  app.add_option("--prune-ratio", c.scr.rsd.prune_ratio, "RSD r_d")->capture_default_str()->check(CLI::Range(0.0, 0.9));
  app.add_option("--rsd-second-stage", args->second_stage, "RSD second stage as intended or as released (bug)")
      ->capture_default_str()
      ->check(CLI::IsMember({"intended", "released"}));
  app.add_option("--passes", c.features.passes, "Augmented encoder passes over the training frames")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--scr-passes", c.features.scr_passes, "Passes that also fill the SCR descriptor cache")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--map-voxel", c.map_voxel_m,
                 "Cell size (m) of the scene map stored for pose refinement (eval --refine); 0 = no map")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 100.0));
  app.add_option(
         "--augment-yaw", c.features.augment.yaw_deg,
         "Largest yaw (degrees) of the passes' augmentation; 180 = any heading (sensors that turn, docs/training.md)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 180.0));
  app.add_option("--augment-yaw-probability", c.features.augment.yaw_probability,
                 "Share of augmented frames that are turned (released: 0.5)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--cache-voxels", c.features.max_voxels_per_frame, "Cached stride-8 voxels per frame and pass")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--scg-epochs", c.scg.epochs, "Classifier epochs")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--scg-batch", c.scg.batch, "Classifier batch")->capture_default_str()->check(CLI::Range(2, 1 << 20));
  app.add_option("--scr-epochs", c.scr.epochs, "Regressor epochs")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--frames-per-step", c.scr.frames_per_step, "Regressor frames per step")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--voxels-per-frame", c.scr.voxels_per_frame, "Regressor voxel samples per frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--max-lr", c.scr.max_lr, "Regressor one-cycle peak learning rate")->capture_default_str();
  app.add_option("--seed", c.features.seed, "Seed of the augmentation draws")->capture_default_str();
  app.add_flag("--restart", args->restart, "Ignore an existing training checkpoint and start over");
  app.add_flag("--deterministic-reduce", args->deterministic_reduce,
               "Under mpirun: SCR in fixed units of 32 frames summed in a fixed order, so that any number of "
               "ranks gives bit-identical weights (slower; docs/scale-out.md)");
  return [args] { return runTrain(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("train", setupTrain);

}  // namespace lightloc::cli
