// `lightloc dataset <manifest.json>`: opens every sequence of a manifest and prints what was read
// (frames, time span, path length, point counts on a few evenly spaced frames, dropped points),
// so a manifest can be checked before training. Bad input surfaces as InputError (exit 2).
#include "lightloc/data/manifest.h"
#include "lightloc/data/sequence.h"
#include "tools/lightloc/command.h"

#include <algorithm>
#include <cstdio>
#include <string>

namespace lightloc::cli {

namespace {

struct DatasetOptions {
  std::string manifest;
  size_t sample_frames = 5;
};

void printSequence(const char* role, const data::SequenceSpec& spec, size_t sample_frames) {
  const data::Sequence sequence = data::openSequence(spec);
  std::printf("%s %s (%s, %s)\n", role, sequence.name().c_str(), spec.format.c_str(), spec.path.c_str());
  std::printf("  frames       %zu\n", sequence.size());
  std::printf("  time span    %.3f s (%.6f .. %.6f)\n", sequence.duration(), sequence.frame(0).timestamp,
              sequence.frame(sequence.size() - 1).timestamp);
  std::printf("  path length  %.2f m\n", sequence.pathLength());

  const size_t samples = std::min(sample_frames, sequence.size());
  if (samples == 0) return;
  size_t min_points = SIZE_MAX, max_points = 0, total_points = 0, dropped = 0, far = 0;
  for (size_t k = 0; k < samples; ++k) {
    // Evenly spaced, always including the first and (when samples > 1) the last frame.
    const size_t index = samples == 1 ? 0 : k * (sequence.size() - 1) / (samples - 1);
    const data::PointCloud cloud = sequence.loadPoints(index);
    min_points = std::min(min_points, cloud.points.size());
    max_points = std::max(max_points, cloud.points.size());
    total_points += cloud.points.size();
    dropped += cloud.dropped_nonfinite;
    far += cloud.dropped_far;
  }
  std::printf("  points       min %zu, mean %.0f, max %zu over %zu frames\n", min_points,
              static_cast<double>(total_points) / static_cast<double>(samples), max_points, samples);
  std::printf("  non-finite   %zu points dropped in those frames\n", dropped);
  std::printf("  far          %zu points beyond %.0f m dropped in those frames%s\n", far,
              static_cast<double>(data::kMaxPointCoordinate), far > 0 ? " (check the scans' unit)" : "");
}

std::function<int()> setupDataset(CLI::App& app) {
  app.description("Check a dataset manifest: open every sequence and print frames, span, path and points");
  auto options = std::make_shared<DatasetOptions>();
  app.add_option("manifest", options->manifest, "dataset manifest (JSON, see docs/data.md)")->required();
  app.add_option("--sample-frames", options->sample_frames, "frames per sequence to load for point statistics")
      ->check(CLI::NonNegativeNumber);
  return [options] {
    const data::Manifest manifest = data::readManifest(options->manifest);
    std::printf("manifest %s: %s, sensor %s, voxel %.3f m, %zu train + %zu test sequences\n", manifest.file.c_str(),
                manifest.name.c_str(), manifest.sensor.c_str(), manifest.voxel_size, manifest.train.size(),
                manifest.test.size());
    for (const auto& spec : manifest.train) printSequence("train", spec, options->sample_frames);
    for (const auto& spec : manifest.test) printSequence("test ", spec, options->sample_frames);
    return 0;
  };
}

}  // namespace

LIGHTLOC_COMMAND("dataset", setupDataset);

}  // namespace lightloc::cli
