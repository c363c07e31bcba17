// The local map of the built-in LiDAR odometry: points bucketed in a hash of cubic voxels, a
// bounded number per voxel, in the manner of KISS-ICP (Vizzo et al., RA-L 2023). Nearest-neighbour
// queries look at the 27 voxels around the query, which is exact for distances up to one voxel.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

namespace lightloc::slam {

using Voxel = Eigen::Vector3i;

struct VoxelHash {
  std::size_t operator()(const Voxel& v) const {
    // The spatial hash of Teschner et al. (2003), the one KISS-ICP uses.
    const auto x = static_cast<std::uint32_t>(v.x()), y = static_cast<std::uint32_t>(v.y()),
               z = static_cast<std::uint32_t>(v.z());
    return static_cast<std::size_t>((x * 73856093u) ^ (y * 19349669u) ^ (z * 83492791u));
  }
};

// Voxel index of `p` for cubes of side `voxel_size`.
inline Voxel voxelOf(const Eigen::Vector3d& p, double voxel_size) {
  return (p / voxel_size).array().floor().cast<int>();
}

// Keeps the first point that falls in each voxel of side `voxel_size` (input order decides, so the
// result is deterministic); throws InputError for voxel_size <= 0.
std::vector<Eigen::Vector3d> voxelDownsample(const std::vector<Eigen::Vector3d>& points, double voxel_size);

// Owns the map points (world frame) grouped by voxel.
class VoxelHashMap {
 public:
  // voxel_size [m] and max_points_per_voxel must be positive (InputError otherwise).
  VoxelHashMap(double voxel_size, int max_points_per_voxel);

  // Adds world-frame points; a voxel that already holds max_points_per_voxel points ignores more.
  void addPoints(const std::vector<Eigen::Vector3d>& points);

  // Drops every voxel whose first point is at least max_distance from `origin`.
  void removeFar(const Eigen::Vector3d& origin, double max_distance);

  // Nearest map point to `query` among the 27 surrounding voxels and its squared distance;
  // the distance is infinite when those voxels are empty.
  std::pair<Eigen::Vector3d, double> nearest(const Eigen::Vector3d& query) const;

  // All map points (order unspecified), e.g. to save or view the local map.
  std::vector<Eigen::Vector3d> points() const;

  // Whether the map holds no voxel, how many it holds, and their side [m].
  bool empty() const { return voxels_.empty(); }
  std::size_t voxelCount() const { return voxels_.size(); }
  double voxelSize() const { return voxel_size_; }

 private:
  double voxel_size_;
  int max_points_per_voxel_;
  std::unordered_map<Voxel, std::vector<Eigen::Vector3d>, VoxelHash> voxels_;
};

}  // namespace lightloc::slam
