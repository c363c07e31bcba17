// The embeddable LightLoc localizer: load a model file once, then turn LiDAR scans into poses in
// the dataset's world frame. This is the API a robot program links (docs/localization.md).
#pragma once

#include "lightloc/localize/map_pose_search.h"
#include "lightloc/localize/memory_pose_search.h"
#include "lightloc/localize/oracle.h"
#include "lightloc/localize/pose_refinement.h"
#include "lightloc/localize/pose_solver.h"
#include "runtime/context.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace lightloc::rt {
class Stream;
}
namespace lightloc::model {
class LightLocModel;
}

namespace lightloc::localize {

// How a localizer turns correspondences into a pose.
struct LocalizerOptions {
  SolverConfig solver;  // solver kind and settings (the seeds live there)
  // Frames with fewer stride-8 correspondences than this fail before the solver runs: a handful of
  // 2 m cells cannot outvote wrong predictions.
  std::size_t min_correspondences = 10;
  // Memory-regressor models: which classes' memories are searched and how a pose is chosen.
  MemoryPoseOptions memory;
  // Refinement of the solved pose against the model's scene map (models with a map only).
  RefineOptions refine;
  // When even the hypothesis check finds no pose on the map: the search around the hypotheses
  // (MapPoseSearch; models with a map, refinement and the check on).
  MapSearchOptions map_search;
};

// Options for the solver named `solver_name` ("sc2pcr" or "ransac", InputError naming `field`
// otherwise) with `seed` in both solvers' settings, the rest at their defaults.
LocalizerOptions makeLocalizerOptions(std::string_view solver_name, uint64_t seed, std::string_view field = "--solver");

// Why a frame has no usable pose.
enum class LocalizationStatus {
  kOk,
  kTooFewCorrespondences,  // the scan covers too few voxels
  kSolverFailed,           // the solver found no supported pose
  kUnreadable,             // the scan could not be read or processed (the reason names file and cause)
};

// Wall-clock milliseconds of each stage of one localize() call (docs/localization.md, "times").
struct StageTimes {
  double voxelize_ms = 0.0;  // host transforms, upload, voxelization and every map the encoder needs
  double encoder_ms = 0.0;   // sparse encoder and the 8^3 pooling of the source points
  double heads_ms = 0.0;     // classifier and regressor, and the downloads
  double solver_ms = 0.0;    // pose solver on the host
  double total() const { return voxelize_ms + encoder_ms + heads_ms + solver_ms; }
};

// The outcome of localizing one scan. `sensor_to_world` is meaningful only when ok().
struct LocalizationResult {
  LocalizationStatus status = LocalizationStatus::kSolverFailed;
  std::string failure;                                                // why, when not ok
  Eigen::Isometry3d sensor_to_world = Eigen::Isometry3d::Identity();  // world frame of the dataset
  double inlier_ratio = 0.0;
  std::size_t inliers = 0;
  std::size_t correspondences = 0;         // stride-8 voxels: (LiDAR point, predicted world point) pairs
  std::size_t input_voxels = 0;            // stride-1 voxels of the scan
  uint32_t predicted_class = 0;            // the classifier's region
  double confidence = 0.0;                 // softmax probability of predicted_class
  std::vector<float> class_probabilities;  // the classifier's softmax over all classes
  // Memory models: the share of the scan's stride-8 points the pose lays within map_radius_m of a
  // stored point (PointMap::overlap; -1 when not computed), a measure of how sure the pose is, and
  // how many classes' memories were searched.
  double map_overlap = -1.0;
  uint32_t classes_searched = 0;
  // Models with a scene map: whether the pose was refined on it (PoseRefiner), and the share of
  // the thinned scan the final pose lays within the refinement's end distance of the map (-1 when
  // not run: no map, refinement off, no pose, or the oracle).
  bool refined = false;
  double refine_fitness = -1.0;
  // Poses refined (the solver's and, below RefineOptions::verify_below_fitness, its runners-up),
  // and whether a runner-up replaced the solver's pose.
  uint32_t hypotheses_refined = 0;
  bool hypothesis_switched = false;
  // Whether the map search ran (no refined hypothesis reached verify_below_fitness) and whether its
  // pose replaced the solver's.
  bool map_searched = false;
  bool map_search_switched = false;
  // eval only: the fitness the refinement reaches from the ground-truth pose (how well the map
  // covers this scan: below verify_below_fitness even the right pose is refused); -1 when not run.
  double truth_fitness = -1.0;
  // The class whose memory gave the pose (a memory model searches several); predicted_class otherwise.
  uint32_t searched_class = 0;
  Eigen::Vector3d class_centre = Eigen::Vector3d::Zero();  // that region's centre, world frame
  // Hierarchical models only (paper Sec. 3.2): the level-2 decision inside predicted_class.
  bool hierarchical = false;
  uint32_t fine_class = 0;                                // predicted_class * k2 + level-2 class
  double hierarchical_confidence = 0.0;                   // p(level 1) * p(level 2): the Kalman filter's c
  Eigen::Vector3d fine_centre = Eigen::Vector3d::Zero();  // that fine cluster's centre, world frame
  StageTimes times;
  uint64_t submits = 0;  // Vulkan queue submits this scan cost (uploads, streams, downloads)
  bool ok() const { return status == LocalizationStatus::kOk; }
};

// The name of `status` as written to CSV files ("ok", "too_few_correspondences", "solver_failed",
// "unreadable").
std::string statusName(LocalizationStatus status);

// Owns one loaded model and the GPU objects it reuses from call to call. localize() serialises
// its callers with a mutex, so other threads may load data or call it concurrently.
class Localizer {
 public:
  // Loads `model_file` on `context` (which the caller keeps alive for the localizer's life).
  // InputError naming the file for a missing or bad model, or invalid solver options.
  Localizer(rt::Context& context, const std::filesystem::path& model_file, const LocalizerOptions& options = {});
  // Creates its own Vulkan context from `context_options`, then loads as above.
  Localizer(const rt::ContextOptions& context_options, const std::filesystem::path& model_file,
            const LocalizerOptions& options = {});
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  // Localizes one scan (x, y, z, intensity in the sensor frame; intensity ignored). InputError
  // naming the field for an empty scan or a non-finite point; a scan that cannot be localized
  // returns a result whose status says why, never a pose flagged ok.
  LocalizationResult localize(std::span<const Eigen::Vector4f> points);

  // The oracle run of the same path: the scene coordinates are the ground truth of `points` under
  // their true `sensor_to_world` pose (pooled world coordinates of the stride-8 voxels, as training
  // computes its targets), degraded by `oracle` with draws keyed by `frame_key`; the classifier still
  // runs (the result's class fields). InputError as localize(), or for invalid oracle options.
  LocalizationResult localizeOracle(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d& sensor_to_world,
                                    const OracleOptions& oracle, uint64_t frame_key);

  // The refinement's fitness from the pose `sensor_to_world` (world frame) for the scan `points`:
  // an instrument, how much of the scan even the right pose lays on the map. -1 without a refiner.
  double truthFitness(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d& sensor_to_world);

  // The loaded model (its mean, centres and config); owned by the localizer.
  const model::LightLocModel& model() const { return *model_; }
  // The options it was built with, the file it loaded, and the context it runs on (its own or the caller's).
  const LocalizerOptions& options() const { return options_; }
  const std::filesystem::path& modelFile() const { return model_file_; }
  rt::Context& context() { return context_; }

 private:
  // Validates the options and loads the model, its memory search and its refiner (both constructors).
  void load();
  // The shared path: with `truth` (and `oracle`) set, the scene coordinates are the degraded truth.
  LocalizationResult run(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d* truth,
                         const OracleOptions* oracle, uint64_t frame_key);

  std::unique_ptr<rt::Context> owned_context_;  // set only by the ContextOptions constructor
  rt::Context& context_;
  std::filesystem::path model_file_;
  LocalizerOptions options_;
  std::unique_ptr<model::LightLocModel> model_;
  std::unique_ptr<MemoryPoseSearch> memory_search_;  // memory-regressor models only
  std::unique_ptr<PoseRefiner> refiner_;             // models with a scene map, refinement on
  std::unique_ptr<MapPoseSearch> map_search_;        // ... and the hypothesis check and the search on
  std::unique_ptr<rt::Stream> stream_;               // reused: its command pool and descriptor pools persist
  std::mutex mutex_;
};

}  // namespace lightloc::localize
