// The scene's point map: the world coordinates the scene memory stores (one per stored voxel),
// hashed on a grid, to score a pose hypothesis by how much of the scan it lays onto the mapped
// scene. Used to choose between the poses solved from several classes' memories: a wrong place's
// pose agrees with a few of its own chance matches (its inlier count), but lays the scan onto
// empty space; the true place's lays most of it onto surfaces the training drives saw.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstdint>
#include <unordered_map>
#include <vector>

namespace lightloc::localize {

class PointMap {
 public:
  PointMap() = default;
  // Hashes `points` (3 x N, any frame) with cells of `radius` metres. InputError unless radius > 0
  // and every point is finite.
  PointMap(const Eigen::Matrix3Xf& points, double radius);

  // The fraction of `points` (3 x N) that `pose` maps to within `radius` of a map point; 0 for no
  // points or an empty map.
  double overlap(const Eigen::Matrix3Xd& points, const Eigen::Isometry3d& pose) const;

  std::size_t size() const { return static_cast<std::size_t>(points_.cols()); }
  double radius() const { return radius_; }

 private:
  bool hasPointNear(const Eigen::Vector3d& p) const;

  Eigen::Matrix3Xf points_;
  double radius_ = 1.0;
  std::unordered_map<uint64_t, std::vector<uint32_t>> cells_;  // cell key -> point indices
};

}  // namespace lightloc::localize
