// One scan -> one pose: voxelize, encode, predict world coordinates, solve the rigid transform.
#include "lightloc/localize/localizer.h"

#include "base/error.h"
#include "lightloc/model/frame_input.h"
#include "lightloc/model/lightloc_model.h"
#include "ops/sparse/coordinate_manager.h"
#include "runtime/stream.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

namespace lightloc::localize {

namespace {

using Clock = std::chrono::steady_clock;

double millisecondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double, std::milli>(to - from).count();
}

void validateOptions(const LocalizerOptions& options, const std::filesystem::path& model_file) {
  const std::string where = "localizer for " + model_file.string() + ": ";
  try {
    if (options.solver.kind == SolverKind::kRansac) {
      validateConfig(options.solver.ransac);
    } else {
      validateConfig(options.solver.sc2pcr);
    }
    validateRefineOptions(options.refine);
    validateMapSearchOptions(options.map_search);
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
  // The solvers need three points for a rotation; fewer would let a degenerate fit through.
  if (options.min_correspondences < 3) {
    throw InputError(where + "min_correspondences must be at least 3, got " +
                     std::to_string(options.min_correspondences));
  }
  try {
    validateMemoryPoseOptions(options.memory);
  } catch (const InputError& e) {
    throw InputError(where + e.what());
  }
}

}  // namespace

LocalizerOptions makeLocalizerOptions(std::string_view solver_name, uint64_t seed, std::string_view field) {
  LocalizerOptions options;
  options.solver.kind = parseSolverKind(solver_name, field);
  options.solver.ransac.seed = seed;
  options.solver.sc2pcr.seed = seed;
  return options;
}

std::string statusName(LocalizationStatus status) {
  switch (status) {
    case LocalizationStatus::kOk: return "ok";
    case LocalizationStatus::kTooFewCorrespondences: return "too_few_correspondences";
    case LocalizationStatus::kSolverFailed: return "solver_failed";
    case LocalizationStatus::kUnreadable: return "unreadable";
  }
  return "unknown";
}

Localizer::Localizer(rt::Context& context, const std::filesystem::path& model_file, const LocalizerOptions& options)
    : context_(context), model_file_(model_file), options_(options) {
  load();
}

Localizer::Localizer(const rt::ContextOptions& context_options, const std::filesystem::path& model_file,
                     const LocalizerOptions& options)
    : owned_context_(rt::Context::create(context_options)),
      context_(*owned_context_),
      model_file_(model_file),
      options_(options) {
  load();
}

void Localizer::load() {
  validateOptions(options_, model_file_);
  model_ = model::LightLocModel::load(context_, model_file_);
  stream_ = std::make_unique<rt::Stream>(context_);
  if (model_->config().regressor_kind == model::RegressorKind::kMemory) {
    memory_search_ = std::make_unique<MemoryPoseSearch>(context_, model_->memory, options_.memory);
  }
  if (options_.refine.enabled && !model_->map.empty()) {
    refiner_ = std::make_unique<PoseRefiner>(model_->map.points(), options_.refine);
    // The hypothesis check needs runners-up from the solver.
    if (options_.refine.verify_below_fitness > 0 && options_.refine.hypotheses > 1) {
      options_.solver.sc2pcr.alternatives = options_.refine.alternatives_per_solve;
      if (options_.map_search.enabled) {
        map_search_ = std::make_unique<MapPoseSearch>(model_->map.points(), *refiner_, options_.map_search);
      }
    }
  }
}

Localizer::~Localizer() = default;

LocalizationResult Localizer::localize(std::span<const Eigen::Vector4f> points) {
  return run(points, nullptr, nullptr, 0);
}

LocalizationResult Localizer::localizeOracle(std::span<const Eigen::Vector4f> points,
                                             const Eigen::Isometry3d& sensor_to_world, const OracleOptions& oracle,
                                             uint64_t frame_key) {
  validateOracle(oracle);
  if (!sensor_to_world.matrix().allFinite()) throw InputError("localize oracle: the frame's pose is not finite");
  return run(points, &sensor_to_world, &oracle, frame_key);
}

double Localizer::truthFitness(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d& sensor_to_world) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!refiner_ || points.empty()) return -1.0;
  // The same scan the localizer refines (the LiDAR side as the encoder saw it: flipped when the
  // model flips, batch.lidar()), in the model's mean-centred frame.
  model::FrameBatch batch;
  batch.add(points, nullptr, model_->mean, model::Augmentation{}, model_->config().voxels, "truth fitness: points",
            model_->config().coordinate_scale);
  const Eigen::Matrix3Xd scan =
      PoseRefiner::thin(batch.lidar(), batch.points(), options_.refine.scan_voxel_m, options_.refine.max_points);
  Eigen::Isometry3d centred = sensor_to_world;
  centred.translation() -= model_->mean;
  return refiner_->refine(scan, centred).fitness;
}

LocalizationResult Localizer::run(std::span<const Eigen::Vector4f> points, const Eigen::Isometry3d* truth,
                                  const OracleOptions* oracle, uint64_t frame_key) {
  // One caller at a time: the stream and the model's scratch tensors are shared state.
  const std::lock_guard<std::mutex> lock(mutex_);
  LocalizationResult result;
  model::LightLocModel& model = *model_;
  const model::ModelConfig& config = model.config();

  const Clock::time_point start = Clock::now();
  const uint64_t submits_before = context_.submits();
  model::FrameBatch batch;
  // With a true pose the batch also carries the training targets (mean-centred, in the model's
  // coordinate scale), pooled by the encoder pass onto its own stride-8 cells.
  batch.add(points, truth, model.mean, model::Augmentation{}, config.voxels, "localize: points",
            config.coordinate_scale);
  // The coordinate manager caches maps per input, so a fresh one per scan keeps memory flat.
  ops::sparse::CoordinateManager manager(context_);
  // Every map the encoder needs is built here, in two submits; the encoder and the heads then run
  // in one more (a level-2 head in a fourth): docs/performance.md, "Submits per scan".
  const model::VoxelizedBatch voxelized =
      model::voxelizeBatch(*stream_, manager, batch, config.voxels, model.encoder().mapPlan());
  result.input_voxels = voxelized.input_voxels.at(0);
  const Clock::time_point voxelized_at = Clock::now();

  const model::EncodedBatch encoded = model::encodeVoxels(*stream_, manager, model.encoder(), voxelized);
  const int encoder_end = stream_->recordMark();
  const model::Prediction prediction = model::predict(*stream_, model, encoded);
  const int heads_end = stream_->recordMark();
  stream_->submitAndWait();
  // The heads' GPU time, from the marks, belongs to the heads stage, not to the encoder's submit.
  const std::vector<double>& marks = stream_->markMs();
  const double heads_gpu_ms =
      heads_end > 0 && marks.size() > static_cast<size_t>(heads_end) ? marks[heads_end] - marks[encoder_end] : 0.0;
  const Clock::time_point encoded_at = Clock::now() - std::chrono::duration_cast<Clock::duration>(
                                                          std::chrono::duration<double, std::milli>(heads_gpu_ms));
  const std::vector<float> logits = prediction.logits.download();
  std::vector<float> coordinates = prediction.coordinates.download();
  const std::vector<float> lidar = encoded.lidar_points.download();
  if (truth) {
    // The oracle: the pooled targets in metres (mean-centred, like the regressor's output).
    coordinates = encoded.world_points.download();
    for (float& c : coordinates) c *= config.coordinate_scale;
  }
  Clock::time_point predicted_at = Clock::now();

  const auto [predicted_class, confidence] = model::classConfidence(logits, 1, model.classes()).at(0);
  // A memory model searches the memory of each of its most probable classes (searchClasses).
  result.class_probabilities = model::softmaxRows(logits, 1, model.classes());
  const bool memory = !truth && memory_search_;
  std::vector<float> descriptors;
  if (memory) descriptors = encoded.descriptors.features.download();
  result.predicted_class = predicted_class;
  result.searched_class = predicted_class;
  result.confidence = confidence;
  result.class_centre = model.centres.at(predicted_class) + model.mean;
  if (model.hierarchical()) {
    // The level-2 head is conditioned on the level-1 probabilities, known only after this download.
    const ops::Tensor& fine_logits =
        model::predictFine(*stream_, model, prediction.pooled, model::softmaxRows(logits, 1, model.classes()));
    stream_->submitAndWait();
    const uint64_t k2 = model.config().hierarchy->classes;
    const model::HierarchicalClass fine =
        model::hierarchicalClasses(logits, fine_logits.download(), 1, model.classes(), k2).at(0);
    result.hierarchical = true;
    result.fine_class = fine.fine;
    result.hierarchical_confidence = fine.confidence;
    result.fine_centre = model.fine_centres.at(fine.fine) + model.mean;
    predicted_at = Clock::now();  // the level-2 head is part of the heads stage
  }

  const std::size_t n = coordinates.size() / 3;
  result.correspondences = n;
  // The solver works in the model's mean-centred frame (well-conditioned even for UTM-sized
  // worlds); the mean is added to the translation afterwards. Source points are the LiDAR side as
  // the encoder saw it (z-flipped when the model flips): the released code pairs those with the
  // unflipped poses, so the solved transform is the dataset's own sensor-to-world pose.
  Eigen::Matrix3Xd source(3, n), target(3, n);
  for (std::size_t r = 0; r < n; ++r) {
    for (int k = 0; k < 3; ++k) source(k, r) = lidar[3 * r + k];
  }
  auto setTarget = [&](const std::vector<float>& values) {
    for (std::size_t r = 0; r < n; ++r)
      for (int k = 0; k < 3; ++k) target(k, r) = values[3 * r + k];
    if (oracle) degradeOracle(target, *oracle, frame_key);
  };
  if (!memory) setTarget(coordinates);
  if (n < options_.min_correspondences) {
    result.status = LocalizationStatus::kTooFewCorrespondences;
    result.failure = std::to_string(n) + " correspondences (stride-8 voxels), fewer than the " +
                     std::to_string(options_.min_correspondences) + " required";
  } else if (!memory && !target.allFinite()) {
    result.status = LocalizationStatus::kSolverFailed;
    result.failure = "the model predicted non-finite world coordinates";
  } else {
    PoseEstimate estimate;
    std::vector<PoseCandidate> runners_up;
    if (!memory) {
      estimate = solvePose(source, target, options_.solver);
      for (const Eigen::Isometry3d& pose : estimate.alternatives) runners_up.push_back({pose, predicted_class, -1.0});
    } else {
      MemoryPose found =
          memory_search_->solve(*stream_, descriptors, source, result.class_probabilities, options_.solver);
      estimate = found.estimate;
      runners_up = std::move(found.runners_up);
      result.searched_class = found.searched_class;
      result.map_overlap = found.map_overlap;
      result.classes_searched = found.classes_searched;
    }
    result.inliers = estimate.inliers;
    result.inlier_ratio = estimate.inlier_ratio;
    if (estimate.ok && refiner_ && !truth) {
      const Eigen::Matrix3Xd scan =
          PoseRefiner::thin(batch.lidar(), batch.points(), options_.refine.scan_voxel_m, options_.refine.max_points);
      std::vector<Eigen::Isometry3d> runner_up_poses;
      runner_up_poses.reserve(runners_up.size());
      for (const PoseCandidate& candidate : runners_up) runner_up_poses.push_back(candidate.pose);
      const VerifiedPose verified = refiner_->refineBest(scan, estimate.pose, runner_up_poses);
      const RefinedPose& refined = verified.refined;
      result.hypotheses_refined = verified.poses_refined;
      if (verified.runner_up >= 0) {
        const PoseCandidate& chosen = runners_up[static_cast<std::size_t>(verified.runner_up)];
        result.searched_class = chosen.class_index;
        result.map_overlap = chosen.map_overlap;
        result.hypothesis_switched = true;
      }
      RefinedPose chosen = refined;
      if (map_search_ && refined.fitness < options_.refine.verify_below_fitness) {
        // No hypothesis lies on the map: search around them all, the refined first.
        std::vector<Eigen::Isometry3d> around{refined.pose};
        around.insert(around.end(), runner_up_poses.begin(), runner_up_poses.end());
        const MapSearchResult searched = map_search_->search(scan, around);
        result.map_searched = true;
        // Same rule as the check: the searched pose must lie on the map itself.
        if (searched.refined.accepted && searched.refined.fitness >= options_.refine.verify_below_fitness &&
            searched.refined.fitness > refined.fitness) {
          chosen = searched.refined;
          result.map_search_switched = true;
        }
      }
      result.refined = chosen.accepted;
      result.refine_fitness = chosen.fitness;
      estimate.pose = chosen.pose;
    }
    if (estimate.ok) {
      result.status = LocalizationStatus::kOk;
      result.sensor_to_world = estimate.pose;
      result.sensor_to_world.translation() += model.mean;
    } else {
      result.status = LocalizationStatus::kSolverFailed;
      result.failure = estimate.failure;
    }
  }
  const Clock::time_point solved_at = Clock::now();

  result.submits = context_.submits() - submits_before;
  result.times.voxelize_ms = millisecondsBetween(start, voxelized_at);
  result.times.encoder_ms = millisecondsBetween(voxelized_at, encoded_at);
  result.times.heads_ms = millisecondsBetween(encoded_at, predicted_at);
  result.times.solver_ms = millisecondsBetween(predicted_at, solved_at);
  return result;
}

}  // namespace lightloc::localize
