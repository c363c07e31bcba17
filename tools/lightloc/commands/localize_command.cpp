// `lightloc localize`: runs a trained model on the sequences of a manifest and writes the
// predicted trajectories (KITTI, TUM) and a per-frame table (see docs/localization.md).
#include "lightloc/data/manifest.h"
#include "lightloc/data/output_files.h"
#include "lightloc/data/sequence.h"
#include "lightloc/localize/localizer.h"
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

struct LocalizeArgs {
  SequenceOptions seq;  // --manifest, --split, --sequence, --frames, --solver, --seed
  std::string model;
  std::string out;
};

int runLocalize(const LocalizeArgs& args) {
  const data::Manifest manifest = data::readManifest(args.seq.manifest);
  const std::vector<data::SequenceSpec> specs = localize::selectSequences(manifest, args.seq.split, args.seq.sequence);
  const localize::FrameRange range =
      args.seq.frames ? localize::parseFrameRange(*args.seq.frames, "--frames") : localize::FrameRange{};
  localize::Localizer localizer(rt::ContextOptions::fromEnvironment(), args.model, localizerOptions(args.seq));
  std::fprintf(stderr, "localize: model %s (%llu classes, voxel %.2f m) on %s, solver %s\n", args.model.c_str(),
               static_cast<unsigned long long>(localizer.model().classes()),
               localizer.model().config().voxels.voxel_size, localizer.context().description().name.c_str(),
               args.seq.solver.c_str());
  localize::warnOnVoxelMismatch(manifest, localizer);
  data::createOutputFolder(args.out, "--out");

  for (const data::SequenceSpec& spec : specs) {
    const localize::SelectedFrames selected = localize::selectFrames(data::openSequence(spec), range);
    ProgressBar bar(spec.name, selected.sequence.size(), "frames");
    const auto start = std::chrono::steady_clock::now();
    const std::vector<localize::TrajectoryFrame> frames =
        localize::localizeSequence(localizer, selected, [&](size_t done, size_t) {
          bar.update(done, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        });
    const localize::TrajectoryFiles files = localize::writeTrajectories(args.out, spec.name, frames);
    const std::filesystem::path csv = localize::sequenceOutputPath(args.out, spec.name, ".frames.csv");
    localize::writeFrameCsv(csv, frames);
    size_t posed = 0;
    for (const localize::TrajectoryFrame& f : frames) posed += f.sensor_to_world ? 1 : 0;
    std::printf("%s: %zu of %zu frames localized; wrote %s, %s, %s\n", spec.name.c_str(), posed, frames.size(),
                files.kitti.string().c_str(), files.tum.string().c_str(), csv.string().c_str());
    if (posed < frames.size()) {
      std::printf(
          "%s: %zu frames have no pose (see the status column of the CSV); the trajectory files leave "
          "them out\n",
          spec.name.c_str(), frames.size() - posed);
    }
  }
  return 0;
}

std::function<int()> setupLocalize(CLI::App& app) {
  app.description("Localize the scans of a manifest's sequences with a trained model; write trajectories");
  auto args = std::make_shared<LocalizeArgs>();
  addSequenceOptions(app, args->seq, true);
  app.add_option("--model", args->model, "Model file (lightloc-model)")->required()->check(CLI::ExistingFile);
  app.add_option("--out", args->out, "Output folder")->required();
  return [args] { return runLocalize(*args); };
}

}  // namespace

LIGHTLOC_COMMAND("localize", setupLocalize);

}  // namespace lightloc::cli
