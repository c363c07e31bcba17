// `lightloc eval`: localizes a manifest's sequences with a model (or reads an existing
// trajectory) and scores the poses against the manifest's ground truth: error table, JSON
// metrics, per-frame CSV, trajectories and SVG plots (see docs/localization.md).
#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/output_files.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/baselines.h"
#include "lightloc/localize/evaluation_report.h"
#include "lightloc/localize/localizer.h"
#include "lightloc/localize/pose_solver.h"
#include "lightloc/localize/sequence_localization.h"
#include "lightloc/localize/trajectory_output.h"
#include "lightloc/model/lightloc_model.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"
#include "tools/lightloc/sequence_options.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace lightloc::cli {

namespace {

struct EvalArgs {
  SequenceOptions seq;  // --manifest, --split, --sequence, --frames, --solver, --seed
  std::string model;
  std::string trajectory;
  std::string out;
  bool oracle = false;
  localize::OracleOptions oracle_options;
};

// The predicted frames of one sequence: from the model, or from the --trajectory file.
std::vector<localize::TrajectoryFrame> predictedFrames(const EvalArgs& args, localize::Localizer* localizer,
                                                       const localize::SelectedFrames& selected) {
  if (!localizer) return localize::readTrajectoryForSequence(args.trajectory, selected);
  ProgressBar bar(selected.sequence.name(), selected.sequence.size(), "frames");
  const auto start = std::chrono::steady_clock::now();
  return localize::localizeSequence(
      *localizer, selected,
      [&](size_t done, size_t) {
        bar.update(done, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      },
      args.oracle ? &args.oracle_options : nullptr, /*truth_fitness=*/true);
}

// The baselines' reference from the model and the manifest's training poses; absent (with a
// note) when the manifest lists no training sequence.
std::optional<localize::BaselineReference> baselineReference(const data::Manifest& manifest,
                                                             const localize::Localizer& localizer) {
  if (manifest.train.empty()) {
    std::fprintf(stderr, "eval: %s lists no training sequence: no baselines\n", manifest.file.string().c_str());
    return std::nullopt;
  }
  std::vector<Eigen::Isometry3d> training_poses;
  for (const data::Sequence& sequence : data::openSequences(manifest.train)) {
    for (const data::FrameInfo& info : sequence.frames()) training_poses.push_back(info.sensor_to_world);
  }
  return localize::makeBaselineReference(localizer.model().mean, localizer.model().centres, training_poses);
}

// Scores the baselines on the frames the localizer ran on (their class is the classifier's).
void addBaselines(localize::EvaluationReport& report, const localize::BaselineReference& reference,
                  const std::string& sequence, const std::vector<localize::TrajectoryFrame>& frames,
                  const std::vector<Eigen::Isometry3d>& ground_truth) {
  std::vector<std::optional<Eigen::Isometry3d>> class_centre, training_mean;
  for (const localize::TrajectoryFrame& f : frames) {
    if (f.localization) {
      class_centre.push_back(localize::classCentrePose(reference, f.localization->predicted_class));
      training_mean.push_back(localize::trainingMeanPose(reference));
    } else {
      class_centre.emplace_back();
      training_mean.emplace_back();
    }
  }
  report.addBaseline(localize::kClassCentreBaseline, sequence, class_centre, ground_truth);
  report.addBaseline(localize::kTrainingMeanBaseline, sequence, training_mean, ground_truth);
}

int runEval(const EvalArgs& args) {
  if (args.model.empty() == args.trajectory.empty()) {
    throw InputError("eval: give exactly one of --model (localize, then score) and --trajectory (score a file)");
  }
  const data::Manifest manifest = data::readManifest(args.seq.manifest);
  const std::vector<data::SequenceSpec> specs = localize::selectSequences(manifest, args.seq.split, args.seq.sequence);
  if (args.oracle && args.model.empty()) {
    throw InputError("eval: --oracle needs --model (for its voxel size, flip, mean and coordinate scale)");
  }
  if (!args.trajectory.empty() && specs.size() != 1) {
    throw InputError("--trajectory: " + args.trajectory + " scores one sequence but the " + args.seq.split +
                     " split of " + args.seq.manifest + " has " + std::to_string(specs.size()) +
                     "; name one with --sequence");
  }
  const localize::FrameRange range =
      args.seq.frames ? localize::parseFrameRange(*args.seq.frames, "--frames") : localize::FrameRange{};
  std::unique_ptr<localize::Localizer> localizer;
  if (!args.model.empty()) {
    localizer = std::make_unique<localize::Localizer>(rt::ContextOptions::fromEnvironment(), args.model,
                                                      localizerOptions(args.seq));
    std::fprintf(stderr, "eval: model %s on %s, solver %s\n", args.model.c_str(),
                 localizer->context().description().name.c_str(), args.seq.solver.c_str());
    if (args.oracle) {
      std::fprintf(stderr,
                   "eval: ORACLE run: scene coordinates = ground truth (noise %.3g m, outliers %.3g%%%s); the "
                   "regressor is not used\n",
                   args.oracle_options.noise_sigma_m, 100.0 * args.oracle_options.outlier_fraction,
                   args.oracle_options.constant ? ", constant per frame" : "");
    }
    localize::warnOnVoxelMismatch(manifest, *localizer);
  }
  const std::optional<localize::BaselineReference> baselines =
      localizer ? baselineReference(manifest, *localizer) : std::nullopt;
  data::createOutputFolder(args.out, "--out");

  localize::EvaluationReport report;
  for (const data::SequenceSpec& spec : specs) {
    const localize::SelectedFrames selected = localize::selectFrames(data::openSequence(spec), range);
    std::vector<localize::TrajectoryFrame> frames = predictedFrames(args, localizer.get(), selected);
    std::vector<Eigen::Isometry3d> ground_truth;
    for (const data::FrameInfo& info : selected.sequence.frames()) ground_truth.push_back(info.sensor_to_world);
    report.addSequence(spec.name, frames, ground_truth);
    if (baselines) {
      addBaselines(report, *baselines, spec.name, frames, ground_truth);
      for (size_t i = 0; i < frames.size(); ++i) {
        frames[i].true_class = localize::nearestClassXY(baselines->class_centres, ground_truth[i].translation());
      }
    }
    localize::writeTrajectories(args.out, spec.name, frames);
    localize::writeGroundTruthTrajectories(args.out, spec.name, frames, ground_truth);
    localize::writeFrameCsv(localize::sequenceOutputPath(args.out, spec.name, ".frames.csv"), frames);
  }

  nlohmann::json json = report.toJson();
  json["manifest"] = args.seq.manifest;
  json["split"] = args.seq.split;
  if (localizer) {
    json["model"] = args.model;
    json["solver"] = args.seq.solver;
    if (args.oracle) {
      json["oracle"] = {{"noise_sigma_m", args.oracle_options.noise_sigma_m},
                        {"outlier_fraction", args.oracle_options.outlier_fraction},
                        {"constant", args.oracle_options.constant},
                        {"seed", args.oracle_options.seed}};
    }
  } else {
    json["trajectory"] = args.trajectory;
  }
  const std::filesystem::path metrics = std::filesystem::path(args.out) / "metrics.json";
  writeFileAtomically(metrics, json.dump(2) + "\n");
  const std::vector<std::filesystem::path> plots = report.writePlots(args.out);

  std::printf("%s", report.table().c_str());
  std::printf("metrics: %s\n", metrics.string().c_str());
  std::printf(
      "per sequence in %s: <name>.kitti.txt/.tum.txt (prediction), .gt.kitti.txt/.gt.tum.txt (ground "
      "truth of the same frames), .frames.csv\n",
      args.out.c_str());
  for (const std::filesystem::path& plot : plots) std::printf("plot: %s\n", plot.string().c_str());
  return 0;
}

std::function<int()> setupEval(CLI::App& app) {
  app.description("Score localization against a manifest's ground truth: error table, JSON, CSV, plots");
  auto args = std::make_shared<EvalArgs>();
  addSequenceOptions(app, args->seq, true);
  CLI::Option* model =
      app.add_option("--model", args->model, "Model file: localize, then score")->check(CLI::ExistingFile);
  app.add_option("--trajectory", args->trajectory, "Score this KITTI or TUM trajectory instead of running a model")
      ->check(CLI::ExistingFile)
      ->excludes(model);
  app.add_option("--out", args->out, "Output folder")->required();
  CLI::Option* oracle = app.add_flag("--oracle", args->oracle,
                                     "Replace the regressor's scene coordinates by the ground truth (pooled world "
                                     "coordinates from the true pose): scores the rest of the pipeline; needs --model "
                                     "only for its preprocessing settings");
  app.add_option("--oracle-noise", args->oracle_options.noise_sigma_m,
                 "With --oracle: Gaussian noise per axis on every coordinate, metres")
      ->needs(oracle)
      ->check(CLI::NonNegativeNumber);
  app.add_option("--oracle-outliers", args->oracle_options.outlier_fraction,
                 "With --oracle: this share of the voxels gets the true coordinate of another voxel of the frame")
      ->needs(oracle)
      ->check(CLI::Range(0.0, 1.0));
  app.add_flag("--oracle-constant", args->oracle_options.constant,
               "With --oracle: every voxel gets the frame's mean true coordinate (the per-frame-constant predictor)")
      ->needs(oracle);
  app.footer(
      "Beside the model every table row has two baselines on the same frames: class_centre (the predicted "
      "cluster's centre and its training frames' mean orientation) and training_mean. Frames without a pose "
      "are failures: counted against every share. `--split train` scores the training frames (the fit check).");
  return [args] {
    args->oracle_options.seed = args->seq.seed;
    return runEval(*args);
  };
}

}  // namespace

LIGHTLOC_COMMAND("eval", setupEval);

}  // namespace lightloc::cli
