// Pose search against the scene map: when no pose the solver found lies on the map (the hypothesis
// check failed), score every (x, y, heading) on a grid around those poses by the share of the scan
// that falls into occupied map cells, then refine the best few with ICP. The solver's pose fails
// where the descriptors of a scan seen the other way round match the other side of a symmetric
// site (BALM: poses turned by 180 deg and 9-21 m off): the right pose is then in none of its
// hypotheses, but it is near them, and the raw scan against the map tells it apart (measured right
// poses lay >= 0.77 of the scan on the map, the wrong ones <= 0.68). A correlative scan matcher in
// the manner of 2-D SLAM's loop closure, limited to the neighbourhood the classifier and the solver
// point at.
#pragma once

#include "lightloc/localize/pose_refinement.h"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <span>
#include <vector>

namespace lightloc::localize {

struct MapSearchOptions {
  bool enabled = true;
  double radius_m = 25.0;       // positions within this distance of a hypothesis are scored
  double step_m = 1.0;          // grid spacing of those positions
  double yaw_step_deg = 5.0;    // headings scored at each position (all 360 deg)
  double cell_m = 0.5;          // occupancy cells of the map (each dilated by one cell)
  uint32_t score_points = 512;  // scan points scored per candidate (evenly strided)
  uint32_t refine_top = 8;      // best-scoring distinct candidates refined by ICP
  double distinct_m = 2.0;      // candidates closer than this and within distinct_deg are one
  double distinct_deg = 15.0;
  uint64_t max_cells = uint64_t{1} << 27;  // occupancy grid bound (bytes), guards absurd radii
};

// InputError naming the field for options out of range.
void validateMapSearchOptions(const MapSearchOptions& options);

struct MapSearchResult {
  RefinedPose refined;             // the best refinement (accepted false when none was)
  uint64_t candidates_scored = 0;  // (position, heading) pairs scored
  uint32_t poses_refined = 0;
  double best_score = 0.0;  // occupancy share of the best-scoring candidate
};

// Holds a copy of the map points; thread-compatible (const methods only). The refiner is borrowed
// and must outlive the search.
class MapPoseSearch {
 public:
  // InputError for options out of range or a non-finite map point.
  MapPoseSearch(const Eigen::Matrix3Xf& map_points, const PoseRefiner& refiner, const MapSearchOptions& options);

  // Searches around the positions of `hypotheses` (LiDAR -> map frame; their tilt and height are
  // kept, the heading is searched) for the scan `points` (3 x N, LiDAR frame, thinned). Returns
  // the best accepted refinement; an empty `hypotheses`, scan or map gives an unaccepted result.
  MapSearchResult search(const Eigen::Matrix3Xd& points, std::span<const Eigen::Isometry3d> hypotheses) const;

 private:
  Eigen::Matrix3Xf map_;
  const PoseRefiner& refiner_;
  MapSearchOptions options_;
};

}  // namespace lightloc::localize
