// Pose refinement against the scene map (model::SceneMap): point-to-plane ICP of the thinned scan
// onto the map's cell centroids (normals from each centroid's neighbours), the correspondence distance shrinking from
// start_distance_m to end_distance_m. The solver's pose comes from stride-8 cells (2 m at 0.25 m voxels) whose means
// depend on where the scan's points fell; the raw surfaces pin the pose far tighter. A refinement
// that does not lay enough of the scan onto the map (fitness) is not accepted and the solver's
// pose stands. Refinement does not fix a wrong place: it only sharpens a pose already within
// about start_distance_m of the truth.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <span>
#include <unordered_map>
#include <vector>

namespace lightloc::localize {

struct RefineOptions {
  bool enabled = true;
  uint32_t iterations = 30;
  double start_distance_m = 1.0;  // correspondences farther apart are ignored in the first iteration
  double end_distance_m = 0.3;    // ... and from half the iterations on
  double scan_voxel_m = 0.5;      // the scan is thinned to one point per cell of this size
  uint32_t max_points = 5000;     // then to at most this many (evenly strided)
  double min_fitness = 0.3;       // share of the thinned scan within end_distance_m to accept
  double normal_radius_m = 1.0;   // map neighbours that fit each map point's surface normal
  // Hypothesis check: when the refined pose lays less than this share of the scan on the map, the
  // solver's runner-up poses are refined too, and the one of highest fitness among those that
  // reach this share replaces it (0 = never). A wrong
  // place or a pose turned about a symmetric scene still wins the solver's inlier vote but cannot
  // lay the raw scan onto the map's surfaces.
  double verify_below_fitness = 0.75;   // chosen on balm-val (right poses refine to 0.79-0.95)
  uint32_t hypotheses = 16;             // most poses refined per scan, the solver's own included
  uint32_t alternatives_per_solve = 2;  // runner-up poses asked of each SC2-PCR solve for the check
};

// InputError naming the field for options out of range.
void validateRefineOptions(const RefineOptions& options);

struct RefinedPose {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // the refined pose, or the initial one
  bool accepted = false;                                   // false: `pose` is the initial pose
  double fitness = 0.0;  // share of the thinned scan within end_distance_m of the map, refined pose
  double rmse_m = 0.0;   // RMS distance of those points
  uint32_t iterations = 0;
};

// What PoseRefiner::refineBest chose.
struct VerifiedPose {
  RefinedPose refined;     // the refinement of the chosen pose
  int64_t runner_up = -1;  // index of the runner-up chosen; -1: the first pose
  uint32_t poses_refined = 0;
};

// Holds a hash grid over the map points (copied); thread-compatible (const methods only).
class PoseRefiner {
 public:
  // InputError for options out of range or a non-finite map point.
  PoseRefiner(const Eigen::Matrix3Xf& map_points, const RefineOptions& options);

  // Refines `initial` (LiDAR frame -> map frame) for the scan `points` (3 x N, LiDAR frame).
  RefinedPose refine(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& initial) const;

  // Refines `first`; when its fitness is below options.verify_below_fitness, also the
  // `runners_up` in order (up to options.hypotheses poses in all); a runner-up whose accepted
  // refinement reaches verify_below_fitness and beats the best so far replaces it.
  VerifiedPose refineBest(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& first,
                          std::span<const Eigen::Isometry3d> runners_up) const;

  // One point per `voxel` cell of the `count` xyz triples (the first point of each cell, in input
  // order), then at most `max_points` of them, evenly strided.
  static Eigen::Matrix3Xd thin(std::span<const float> xyz, uint64_t count, double voxel, uint32_t max_points);

  std::size_t mapSize() const { return static_cast<std::size_t>(map_.cols()); }

 private:
  // The nearest map point within `max_distance` of p: its index, or -1.
  int64_t nearest(const Eigen::Vector3d& p, double max_distance) const;
  void computeNormals();
  // Calls visit(index) for every map point in cell c and its 26 neighbours.
  template <class Visit>
  void forEachInNeighbourCells(const int64_t c[3], Visit&& visit) const;

  Eigen::Matrix3Xd map_;
  Eigen::Matrix3Xd normals_;  // unit surface normal per map point; zero where none is clear
  RefineOptions options_;
  double cell_ = 1.0;  // grid cell = start_distance_m, so the 27 neighbouring cells cover any match
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;
};

}  // namespace lightloc::localize
