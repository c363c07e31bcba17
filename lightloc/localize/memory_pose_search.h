// How a scene-memory model turns a scan into a pose: look the scan's descriptors up in the
// memories of its most probable classes, solve a pose from each class's matches, keep the pose
// that lays the most of the scan onto the mapped scene (PointMap); when even that one lays too
// little of it there (the classifier missed the place), search every remaining class too.
// Measured on the default scene (docs/training.md, "The scene memory"): the classifier's top 5
// hold the true class for 83 % of test frames; the fallback finds most of the rest.
#pragma once

#include "lightloc/localize/point_map.h"
#include "lightloc/localize/pose_solver.h"
#include "lightloc/model/memory_search.h"
#include "lightloc/model/scene_memory.h"
#include "runtime/context.h"
#include "runtime/stream.h"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

namespace lightloc::localize {

// Where the nearest-descriptor search runs: the device (a GEMM and a segment max per class), the
// host (Eigen), or by device type (the host on CPU devices such as lavapipe, where it is faster).
enum class MemorySearchPlace { kAuto, kHost, kDevice };

struct MemoryPoseOptions {
  uint32_t classes = 5;  // the most probable classes searched first (at least 1)
  // When the best pose of those lays less than this share of the scan within map_radius_m of the
  // memory's points, every other class is searched as well; 0 = never.
  double fallback_overlap = 0.7;
  double map_radius_m = 1.0;  // PointMap radius; 0 = choose by solver inliers, no fallback
  MemorySearchPlace place = MemorySearchPlace::kAuto;
};

// A pose one class's memory gave: the solver's best for that class or one of its alternatives.
struct PoseCandidate {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  uint32_t class_index = 0;
  double map_overlap = -1.0;  // PointMap::overlap (-1 without a map)
};

// What the search found; `estimate.ok` says whether there is a pose.
struct MemoryPose {
  PoseEstimate estimate;
  uint32_t searched_class = 0;    // the class whose memory gave the pose
  double map_overlap = -1.0;      // PointMap::overlap of that pose (-1 without a map)
  uint32_t classes_searched = 0;  // memories searched (more than `classes` after a fallback)
  // Every pose found but the chosen one (each class's best and its solver's alternatives), by
  // map overlap, most first: what a stricter check (refinement on the scene map) may pick from.
  std::vector<PoseCandidate> runners_up;
};

// Owns the device copy of the memory (when searched there) and the point map; the memory itself
// stays the caller's and must outlive this object.
class MemoryPoseSearch {
 public:
  // InputError for options out of range.
  MemoryPoseSearch(rt::Context& context, const model::SceneMemory& memory, const MemoryPoseOptions& options);
  ~MemoryPoseSearch();

  // The pose of the scan whose stride-8 `descriptors` (rows x channels) and points `source`
  // (3 x rows, the solver's source frame) are given, with the classifier's `probabilities`.
  MemoryPose solve(rt::Stream& stream, const std::vector<float>& descriptors, const Eigen::Matrix3Xd& source,
                   const std::vector<float>& probabilities, const SolverConfig& solver) const;

  bool onDevice() const { return device_ != nullptr; }

 private:
  // Searches `classes` and updates `best` with any pose that lays more of the scan onto the map.
  void searchRound(rt::Stream& stream, const std::vector<float>& descriptors, const Eigen::Matrix3Xd& source,
                   const std::vector<uint32_t>& classes, const SolverConfig& solver, MemoryPose& best) const;

  const model::SceneMemory& memory_;
  MemoryPoseOptions options_;
  std::unique_ptr<model::MemorySearch> device_;  // null: host search
  std::unique_ptr<PointMap> map_;                // null when map_radius_m == 0
};

// Options check: InputError naming the field.
void validateMemoryPoseOptions(const MemoryPoseOptions& options);

}  // namespace lightloc::localize
