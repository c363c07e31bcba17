// `lightloc train-backbone`: pre-trains the scene-agnostic encoder on several scenes at once (one
// regression head per scene, gradients accumulated over the heads; docs/pretraining.md) and writes
// the encoder file that scene training starts from. Checkpoints every epoch next to the output
// (<out>.checkpoint) and resumes from it with --resume; the per-epoch losses go to <out stem>.log.json.
#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/output_files.h"
#include "lightloc/train/backbone_trainer.h"
#include "runtime/context.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"
#include "tools/lightloc/rank_job.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

namespace lightloc::cli {

namespace {

struct TrainBackboneArgs {
  std::vector<std::string> manifests;
  std::string out;
  std::string widths;
  std::string encoder_init = "minkowski";
  uint32_t epochs = 10;
  uint32_t frames_per_step = 4;
  uint32_t voxels_per_frame = 256;
  uint32_t steps_per_epoch = 0;
  std::optional<float> voxel_size;
  double max_lr = 1e-3;
  uint64_t seed = 1;
  bool resume = false;
  bool deterministic_reduce = false;
  uint32_t prefetch_frames = 8;
};

// "16,32,..." -> the 9 encoder widths; InputError naming --widths otherwise.
std::array<uint32_t, 9> parseWidths(const std::string& text) {
  std::array<uint32_t, 9> planes{};
  std::stringstream in(text);
  std::string item;
  size_t n = 0;
  while (std::getline(in, item, ',')) {
    size_t used = 0;
    unsigned long v = 0;
    try {
      v = std::stoul(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || v == 0 || v > 4096 || n >= planes.size()) {
      throw InputError("--widths: '" + text + "' must be 9 comma-separated widths in 1..4096");
    }
    planes[n++] = static_cast<uint32_t>(v);
  }
  if (n != planes.size()) throw InputError("--widths: '" + text + "' has " + std::to_string(n) + " widths, not 9");
  return planes;
}

// The JSON log next to the output: config, scenes and one entry per finished epoch.
void writeLog(const std::filesystem::path& path, train::BackboneTrainer& trainer,
              const std::vector<std::string>& scene_names, double seconds) {
  nlohmann::json epochs = nlohmann::json::array();
  for (const train::BackboneEpochLog& e : trainer.history()) epochs.push_back(e.toJson());
  nlohmann::json skipped = nlohmann::json::object();
  for (size_t s = 0; s < trainer.scenes(); ++s)
    skipped[trainer.scene(s).name] = train::skippedFramesJson(trainer.scene(s).skipped);
  const nlohmann::json log = {{"scenes", scene_names},
                              {"skipped_frames", skipped},
                              {"config", trainer.config().toJson()},
                              {"steps_done", trainer.stepsDone()},
                              {"training_seconds", seconds},
                              {"epochs", epochs}};
  writeFileAtomically(path, log.dump(2) + "\n");
}

int runTrainBackbone(const TrainBackboneArgs& args) {
  RankJob job = openRankJob("train-backbone");
  const std::filesystem::path out(args.out);
  const std::filesystem::path checkpoint = out.string() + ".checkpoint";
  std::filesystem::path log_path = out;
  log_path.replace_extension(".log.json");
  // Before any heavy work: the outputs can be written, and temporaries of a killed run go.
  for (const auto& [file, what] :
       {std::pair{out, "--out"}, std::pair{checkpoint, "checkpoint"}, std::pair{log_path, "log"}}) {
    data::checkOutputFile(file, std::string("train-backbone: ") + what);
    if (!job.root) continue;  // one rank clears: the others' files are its files
    for (const auto& stale : data::removeStaleTemporaries(file)) {
      std::fprintf(stderr, "train-backbone: removed %s (left by a killed run)\n", stale.c_str());
    }
  }

  train::BackboneConfig config;
  if (!args.widths.empty()) config.encoder.conv_planes = parseWidths(args.widths);
  config.epochs = args.epochs;
  config.frames_per_step = args.frames_per_step;
  config.voxels_per_frame = args.voxels_per_frame;
  config.steps_per_epoch = args.steps_per_epoch;
  config.max_lr = args.max_lr;
  config.seed = args.seed;
  config.encoder.seed = args.seed;
  config.encoder.init = args.encoder_init == "he" ? model::EncoderInit::kHeNormal : model::EncoderInit::kMinkowski;

  std::vector<train::BackboneScene> scenes;
  std::vector<std::string> names;
  for (const std::string& m : args.manifests) {
    const data::Manifest manifest = data::readManifest(m);
    if (!args.voxel_size && !scenes.empty() && manifest.voxel_size != config.voxels.voxel_size) {
      throw InputError(m + ": voxel_size: " + std::to_string(manifest.voxel_size) + " differs from the first " +
                       "manifest's; pass --voxel-size");
    }
    config.voxels.voxel_size = args.voxel_size ? *args.voxel_size : static_cast<float>(manifest.voxel_size);
    scenes.push_back(train::sceneFromManifest(m));
    names.push_back(scenes.back().name);
    if (job.root) {
      std::fprintf(stderr, "train-backbone: scene %s: %zu training frames\n", names.back().c_str(),
                   scenes.back().frames());
    }
  }

  train::BackboneParallel parallel;
  parallel.comm = job.comm;
  parallel.deterministic_reduce = args.deterministic_reduce;
  parallel.prefetch_frames = args.prefetch_frames;
  train::BackboneTrainer trainer(*job.context, std::move(scenes), config, parallel);
  for (size_t s = 0; s < trainer.scenes(); ++s) {
    if (trainer.scene(s).skipped.empty() || !job.root) continue;
    std::fprintf(stderr, "train-backbone: scene %s: skipped %zu unusable frame(s) of %zu (warnings above name them)\n",
                 trainer.scene(s).name.c_str(), trainer.scene(s).skipped.size(), trainer.scene(s).frames());
  }
  if (job.root) {
    std::fprintf(stderr,
                 "train-backbone: encoder %llu parameters, %zu heads, %llu steps/epoch x %u epochs, %u frames "
                 "per scene and step%s\n",
                 static_cast<unsigned long long>(trainer.encoder().parameterCount()), trainer.scenes(),
                 static_cast<unsigned long long>(trainer.stepsPerEpoch()), config.epochs, config.frames_per_step,
                 job.comm->size() > 1 ? (", split over " + std::to_string(job.comm->size()) + " ranks" +
                                         (args.deterministic_reduce ? " (deterministic reduction)" : ""))
                                            .c_str()
                                      : "");
  }
  double previous_seconds = 0.0;
  if (args.resume && std::filesystem::exists(checkpoint)) {
    trainer.loadCheckpoint(checkpoint);
    for (const train::BackboneEpochLog& e : trainer.history()) previous_seconds += e.seconds;
    if (job.root) {
      std::fprintf(stderr, "train-backbone: resumed from %s after epoch %u\n", checkpoint.c_str(),
                   trainer.epochsDone());
    }
  }

  // Counts frames so that the bar's rate is frames/s; its ETA covers the whole run.
  const uint64_t frames_per_step = uint64_t(config.frames_per_step) * trainer.scenes();
  ProgressBar bar("train-backbone", trainer.totalSteps() * frames_per_step, "frames");
  double seconds = previous_seconds;
  train::BackboneStepReport last;
  auto on_step = [&](const train::BackboneStepReport& r) {
    seconds += r.seconds;
    last = r;
    if (!job.root) return;
    double mean_loss = 0.0;
    for (double l : r.scene_losses) mean_loss += l / double(r.scene_losses.size());
    char detail[96];
    std::snprintf(detail, sizeof detail, "epoch %u/%u  loss %.3f", r.epoch + 1, config.epochs, mean_loss);
    bar.update((r.global_step + 1) * frames_per_step, seconds, detail);
  };
  auto on_epoch = [&](const train::BackboneEpochLog& e) {
    if (!job.root) return;
    std::string losses;
    for (size_t s = 0; s < e.scene_losses.size(); ++s) {
      char item[96];
      std::snprintf(item, sizeof item, "%s%s %.3f", s ? ", " : "", names[s].c_str(), e.scene_losses[s]);
      losses += item;
    }
    std::fprintf(stderr, "\nepoch %u/%u: loss %s; %.1f frames/s, lr %.2e, grad norm %.3f, %.0f s\n", e.epoch + 1,
                 config.epochs, losses.c_str(), double(e.frames) / std::max(e.seconds, 1e-9), last.lr, last.grad_norm,
                 e.seconds);
    if (job.comm->size() > 1) {
      std::fprintf(stderr, "last step on rank 0: %.3f s = compute %.3f + staging %.3f + exchange %.3f + update\n",
                   last.seconds, last.compute_seconds, last.staging_seconds, last.reduce_seconds);
    }
    writeLog(log_path, trainer, names, seconds);
  };
  const auto start = std::chrono::steady_clock::now();
  trainer.train(checkpoint, on_step, on_epoch);
  if (!job.root) return 0;
  trainer.saveEncoderFile(out, seconds);
  writeLog(log_path, trainer, names, seconds);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("wrote %s (%llu parameters); log %s; checkpoint %s\n", out.c_str(),
              static_cast<unsigned long long>(trainer.encoder().parameterCount()), log_path.c_str(),
              checkpoint.c_str());
  std::printf("training time %.1f s in all (%.1f s in this run)\n", seconds, wall);
  return 0;
}

std::function<int()> setupTrainBackbone(CLI::App& app) {
  app.description("Pre-train the scene-agnostic encoder on several scenes (one regression head per scene)");
  auto args = std::make_shared<TrainBackboneArgs>();
  app.add_option("--scene-manifest", args->manifests, "Manifest of one scene (repeat for each scene)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", args->out, "Output encoder file (.llt)")->required();
  app.add_option("--widths", args->widths, "The 9 encoder widths, comma-separated (default: the released ones)");
  app.add_option("--encoder-init", args->encoder_init,
                 "Initial weights: minkowski (as released) or he (features that still depend on the input "
                 "after 11 layers; docs/pretraining.md)")
      ->capture_default_str()
      ->check(CLI::IsMember({"he", "minkowski"}));
  app.add_option("--epochs", args->epochs, "Epochs")->capture_default_str()->check(CLI::Range(1, 100000));
  app.add_option("--frames-per-step", args->frames_per_step, "Frames per scene and step")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  app.add_option("--voxels-per-frame", args->voxels_per_frame, "Sampled stride-8 voxels per frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  app.add_option("--steps-per-epoch", args->steps_per_epoch,
                 "Steps per epoch (0: the largest scene's frames / frames per step)")
      ->capture_default_str()
      ->check(CLI::Range(0, 10000000));
  app.add_option("--voxel-size", args->voxel_size, "Voxel size in metres (default: the manifests')")
      ->check(CLI::Range(0.01, 10.0));
  app.add_option("--max-lr", args->max_lr, "Peak one-cycle learning rate")
      ->capture_default_str()
      ->check(CLI::Range(1e-7, 1.0));
  app.add_option("--seed", args->seed, "Seed of the initialisation and of every random draw")->capture_default_str();
  app.add_flag("--resume", args->resume, "Continue from <out>.checkpoint when it exists (any number of ranks)");
  app.add_flag("--deterministic-reduce", args->deterministic_reduce,
               "Under mpirun: one pass per frame, summed in a fixed order, so that any number of ranks gives "
               "bit-identical weights (slower; docs/scale-out.md)");
  app.add_option("--prefetch-frames", args->prefetch_frames,
                 "Frames read ahead from disk (memory: this many frames plus one batch)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  return [args] { return runTrainBackbone(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("train-backbone", setupTrainBackbone);

}  // namespace lightloc::cli
