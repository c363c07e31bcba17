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
  app.add_option("--memory-classes", options.memory.classes,
                 "Scene-memory models: search the memories of this many most probable classes first (one solve each)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1 << 20));
  app.add_option("--memory-fallback", options.memory.fallback_overlap,
                 "Scene-memory models: search every class when the best pose lays less than this share of the scan "
                 "onto the memory's points (0 = never)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--map-radius", options.memory.map_radius_m,
                 "Scene-memory models: choose between the classes' poses by the share of the scan they lay within this "
                 "many metres of the memory's points (0 = by solver inliers, no fallback)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  app.add_flag("--no-refine", options.no_refine,
               "Keep the solver's pose: no refinement against the model's scene map (models trained with --map-voxel)");
  app.add_option("--verify-below", options.refine.verify_below_fitness,
                 "Models with a scene map: when the refined pose lays less than this share of the scan on the map, "
                 "refine the solver's runner-up poses too and keep the one that lays the most (0 = never)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  app.add_option(
         "--hypotheses", options.refine.hypotheses,
         "Models with a scene map: at most this many poses refined per scan by that check, the solver's own included")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  app.add_option("--runners-up", options.refine.alternatives_per_solve,
                 "Models with a scene map: runner-up poses asked of each SC2-PCR solve for that check")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  app.add_flag("--no-map-search", options.no_map_search,
               "Models with a scene map: when no hypothesis the check refines lies on the map, keep the best of them "
               "instead of searching positions and headings around them (docs/localization.md)");
  app.add_option("--search-radius", options.map_search.radius_m,
                 "Models with a scene map: that search scores positions within this many metres of the hypotheses")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 200.0));
  app.add_option("--search-yaw-step", options.map_search.yaw_step_deg,
                 "Models with a scene map: degrees between the headings that search scores")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 180.0));
  app.add_option("--solver", options.solver, "Pose solver")
      ->capture_default_str()
      ->check(CLI::IsMember({"sc2pcr", "ransac"}));
  app.add_option("--seed", options.seed, "Solver seed (RANSAC sampling)")->capture_default_str();
}

localize::LocalizerOptions localizerOptions(const SequenceOptions& options) {
  localize::LocalizerOptions out = localize::makeLocalizerOptions(options.solver, options.seed);
  out.memory = options.memory;
  out.refine = options.refine;
  out.refine.enabled = !options.no_refine;
  out.map_search = options.map_search;
  out.map_search.enabled = !options.no_map_search;
  return out;
}

}  // namespace lightloc::cli
