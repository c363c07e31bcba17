// Declaration of the shared sequence/solver options.
#include "tools/lightloc/sequence_options.h"

namespace lightloc::cli {

void addSequenceOptions(CLI::App& app, SequenceOptions& options, bool with_frames) {
  app.add_option("--manifest", options.manifest, "Dataset manifest JSON")->required()->check(CLI::ExistingFile);
  app.add_option("--split", options.split, "Which sequences of the manifest")
      ->capture_default_str()
      ->check(CLI::IsMember({"test", "train"}));
  app.add_option("--sequence", options.sequence, "Only this sequence of the split");
  if (with_frames) {
    app.add_option("--frames", options.frames, "Inclusive frame range a:b within each sequence (a: or :b allowed)");
  }
  app.add_option("--memory-classes", options.memory_classes,
                 "Scene-memory models: search the memories of this many most probable classes (one solve each)")
      ->capture_default_str()->check(CLI::Range(1, 1 << 20));
  app.add_option("--memory-matches", options.memory_matches,
                 "Scene-memory models: also search this many classes whose memories best match the scan's "
                 "descriptors, whatever the classifier says (0 = off)")
      ->capture_default_str()->check(CLI::Range(0, 1 << 20));
  app.add_option("--map-radius", options.map_radius_m,
                 "Scene-memory models: of the poses of the searched classes keep the one that lays the most of "
                 "the scan within this many metres of the memory's points (0 = the most solver inliers)")
      ->capture_default_str()->check(CLI::Range(0.0, 1000.0));
  app.add_option("--solver", options.solver, "Pose solver")
      ->capture_default_str()
      ->check(CLI::IsMember({"sc2pcr", "ransac"}));
  app.add_option("--seed", options.seed, "Solver seed (RANSAC sampling)")->capture_default_str();
}

localize::LocalizerOptions localizerOptions(const SequenceOptions& options) {
  localize::LocalizerOptions out = localize::makeLocalizerOptions(options.solver, options.seed);
  out.memory_classes = options.memory_classes;
  out.memory_matches = options.memory_matches;
  out.map_radius_m = options.map_radius_m;
  return out;
}

}  // namespace lightloc::cli
