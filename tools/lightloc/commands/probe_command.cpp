// `lightloc probe`: is the information there? Closed-form ridge probes from what the regressor
// sees (class, descriptor, LiDAR point) to its targets, on a model's frozen encoder, beside the
// model's own regressor on the same voxels (docs/training.md, "Is the information there?").
#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/manifest.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/metrics_accumulator.h"
#include "lightloc/localize/pose_solver.h"
#include "lightloc/model/lightloc_model.h"
#include "lightloc/train/descriptor_probe.h"
#include "runtime/context.h"
#include "tools/lightloc/command.h"
#include "tools/lightloc/progress_bar.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

namespace lightloc::cli {

namespace {

struct ProbeArgs {
  std::string manifest;
  std::string model;
  std::string out;
  uint32_t voxels_per_frame = 128;
  uint32_t test_voxels_per_frame = 0;  // 0 = voxels_per_frame
  bool solve = false;
  uint32_t frame_step = 1;
  double ridge = 1e-3;
  uint64_t seed = 1;
};

// Every `step`-th frame of the manifest's `split` sequences, with loaders and poses.
struct ProbeFrames {
  std::vector<data::Sequence> sequences;
  std::vector<std::pair<std::size_t, std::size_t>> frames;  // (sequence, frame)
  std::vector<Eigen::Isometry3d> poses;
};

ProbeFrames probeFrames(const std::vector<data::SequenceSpec>& specs, uint32_t step) {
  ProbeFrames out;
  out.sequences = data::openSequences(specs);
  for (std::size_t s = 0; s < out.sequences.size(); ++s) {
    for (std::size_t i = 0; i < out.sequences[s].size(); i += step) {
      out.frames.emplace_back(s, i);
      out.poses.push_back(out.sequences[s].frame(i).sensor_to_world);
    }
  }
  return out;
}

train::ProbeRows collect(rt::Context& context, model::LightLocModel& model, const ProbeFrames& frames,
                         const ProbeArgs& args, const std::string& label, uint32_t voxels_per_frame) {
  ProgressBar bar(label, frames.poses.size(), "frames");
  const auto start = std::chrono::steady_clock::now();
  return train::collectProbeRows(
      context, model,
      [&](std::size_t f) {
        const auto [s, i] = frames.frames[f];
        return frames.sequences[s].loadPoints(i).points;
      },
      frames.poses, voxels_per_frame, args.seed,
      [&](std::size_t done, std::size_t) {
        bar.update(done, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
      });
}

nlohmann::json scoreJson(const train::ProbeScore& s) {
  return {{"l1_m", s.l1}, {"median_error_m", s.median_error}, {"within_2m", s.within_2m}};
}

// Pose errors when a predictor's scene coordinates of every test frame go through the solver
// (SC2-PCR, its defaults): does its accuracy suffice for a pose?
nlohmann::json solvePoses(const model::LightLocModel& model, const train::ProbeRows& train,
                          const train::ProbeRows& test, const ProbeFrames& frames) {
  const uint32_t classes = static_cast<uint32_t>(model.classes());
  const std::vector<std::pair<std::string, std::vector<Eigen::Vector3d>>> predictors = {
      {"nearest occupancy context in true class", train::nearestNeighbourTargets(train, test, classes, true, false)},
      {"nearest descriptor in true class", train::nearestNeighbourTargets(train, test, classes, false, false)},
      {"nearest descriptor in predicted class",
       train::nearestNeighbourTargets(train, test, classes, false, false, train::SearchClasses::kPredicted)},

      {"trained regressor (the model)", test.model},
      {"ground truth (oracle)", test.target}};
  std::printf("\nposes from the test frames' predicted scene coordinates (SC2-PCR defaults):\n");
  std::printf("%-40s %9s %9s %9s %9s %8s\n", "predictor", "mean m", "median m", "mean deg", "med deg", "no pose");
  nlohmann::json out = nlohmann::json::array();
  localize::MetricsAccumulator metrics_of_all;
  for (const auto& [name, predicted] : predictors) {
    localize::MetricsAccumulator metrics;
    for (std::size_t f = 0; f < frames.poses.size(); ++f) {
      std::vector<std::size_t> rows;
      for (std::size_t r = 0; r < test.rows(); ++r)
        if (test.frame[r] == f) rows.push_back(r);
      Eigen::Matrix3Xd source(3, long(rows.size())), target(3, long(rows.size()));
      for (std::size_t i = 0; i < rows.size(); ++i) {
        source.col(long(i)) = test.lidar[rows[i]];
        target.col(long(i)) = predicted[rows[i]];
      }
      Eigen::Isometry3d truth = frames.poses[f];
      truth.translation() -= model.mean;
      const localize::PoseEstimate estimate =
          rows.size() >= 3 ? localize::solvePose(source, target, localize::SolverConfig{}) : localize::PoseEstimate{};
      if (estimate.ok) {
        metrics.add("test", f, truth, estimate.pose);
      } else {
        metrics.addFailure("test");
      }
    }
    const localize::ErrorStatistics s = metrics.summary().overall;
    std::printf("%-40s %9.2f %9.2f %9.2f %9.2f %8zu\n", name.c_str(), s.mean_position_m, s.median_position_m,
                s.mean_orientation_deg, s.median_orientation_deg, s.failures);
    out.push_back({{"name", name}, {"statistics", localize::toJson(s)}});
  }
  return out;
}

int runProbe(const ProbeArgs& args) {
  const data::Manifest manifest = data::readManifest(args.manifest);
  if (manifest.train.empty() || manifest.test.empty()) {
    throw InputError(args.manifest + ": the probe needs both 'train' and 'test' sequences");
  }
  std::unique_ptr<rt::Context> context = rt::Context::create(rt::ContextOptions::fromEnvironment());
  std::unique_ptr<model::LightLocModel> model = model::LightLocModel::load(*context, args.model);
  const ProbeFrames train_frames = probeFrames(manifest.train, args.frame_step);
  const ProbeFrames test_frames = probeFrames(manifest.test, args.frame_step);
  std::fprintf(stderr, "probe: %s on %s: %zu training and %zu test frames, %u voxels each\n", args.model.c_str(),
               context->description().name.c_str(), train_frames.poses.size(), test_frames.poses.size(),
               args.voxels_per_frame);
  const train::ProbeRows train_rows = collect(*context, *model, train_frames, args, "train", args.voxels_per_frame);
  const train::ProbeRows test_rows =
      collect(*context, *model, test_frames, args, "test",
              args.test_voxels_per_frame ? args.test_voxels_per_frame : args.voxels_per_frame);
  const auto results = train::runProbes(train_rows, test_rows, static_cast<uint32_t>(model->classes()), args.ridge);

  std::printf("%-40s %28s   %28s\n", "", "training frames (fit)", "test frames");
  std::printf("%-40s %9s %9s %8s   %9s %9s %8s\n", "predictor", "L1 m", "median m", "<=2 m", "L1 m", "median m",
              "<=2 m");
  nlohmann::json json = {{"model", args.model},
                         {"manifest", args.manifest},
                         {"ridge", args.ridge},
                         {"voxels_per_frame", args.voxels_per_frame},
                         {"train_rows", train_rows.rows()},
                         {"test_rows", test_rows.rows()},
                         {"probes", nlohmann::json::array()}};
  for (const train::ProbeResult& r : results) {
    std::printf("%-40s %9.2f %9.2f %7.1f%%   %9.2f %9.2f %7.1f%%\n", r.name.c_str(), r.train.l1, r.train.median_error,
                100.0 * r.train.within_2m, r.test.l1, r.test.median_error, 100.0 * r.test.within_2m);
    json["probes"].push_back(
        {{"name", r.name}, {"fit", r.fit}, {"train", scoreJson(r.train)}, {"test", scoreJson(r.test)}});
  }
  std::printf(
      "classes are the frames' true clusters (the model row uses the classifier's); L1 = |dx|+|dy|+|dz| as "
      "the SCR loss; '<=2 m' = share of voxels within the solver's inlier threshold\n");
  if (args.solve) json["poses"] = solvePoses(*model, train_rows, test_rows, test_frames);
  if (!args.out.empty()) {
    writeFileAtomically(args.out, json.dump(2) + "\n");
    std::printf("probe: %s\n", args.out.c_str());
  }
  return 0;
}

std::function<int()> setupProbe(CLI::App& app) {
  app.description(
      "Information probe: ridge regressions from class, descriptor and LiDAR point to the scene "
      "coordinates, beside the model's regressor (is the information there?)");
  auto args = std::make_shared<ProbeArgs>();
  app.add_option("--manifest", args->manifest, "Dataset manifest (train and test sequences)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--model", args->model, "Model file (its encoder, classifier, regressor, mean, centres)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--voxels-per-frame", args->voxels_per_frame, "Random stride-8 voxels kept per frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--frame-step", args->frame_step, "Use every N-th frame")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--ridge", args->ridge, "Ridge penalty relative to the mean feature variance")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--test-voxels-per-frame", args->test_voxels_per_frame,
                 "Voxels kept per test frame (default: --voxels-per-frame; use a large number for --solve)");
  app.add_flag("--solve", args->solve, "Also solve every test frame's pose from each predictor's scene coordinates");
  app.add_option("--seed", args->seed, "Seed of the voxel sampling")->capture_default_str();
  app.add_option("--out", args->out, "Also write the results as JSON to this file");
  return [args] { return runProbe(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("probe", setupProbe);

}  // namespace lightloc::cli
