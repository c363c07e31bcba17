// Voxel-hashed local map and voxel downsampling.
#include "lightloc/slam/voxel_hash_map.h"

#include "base/error.h"

#include <cmath>
#include <limits>
#include <string>
#include <unordered_set>

namespace lightloc::slam {

std::vector<Eigen::Vector3d> voxelDownsample(const std::vector<Eigen::Vector3d>& points, double voxel_size) {
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) {
    throw InputError("voxelDownsample: voxel_size must be finite and > 0 (got " + std::to_string(voxel_size) + ")");
  }
  std::unordered_set<Voxel, VoxelHash> seen;
  seen.reserve(points.size());
  std::vector<Eigen::Vector3d> kept;
  kept.reserve(points.size() / 4);
  for (const auto& p : points) {
    if (seen.insert(voxelOf(p, voxel_size)).second) kept.push_back(p);
  }
  return kept;
}

VoxelHashMap::VoxelHashMap(double voxel_size, int max_points_per_voxel)
    : voxel_size_(voxel_size), max_points_per_voxel_(max_points_per_voxel) {
  if (!(voxel_size > 0.0) || !std::isfinite(voxel_size)) {
    throw InputError("VoxelHashMap: voxel_size must be finite and > 0 (got " + std::to_string(voxel_size) + ")");
  }
  if (max_points_per_voxel < 1) {
    throw InputError("VoxelHashMap: max_points_per_voxel must be >= 1 (got " + std::to_string(max_points_per_voxel) +
                     ")");
  }
}

void VoxelHashMap::addPoints(const std::vector<Eigen::Vector3d>& points) {
  for (const auto& p : points) {
    auto [it, inserted] = voxels_.try_emplace(voxelOf(p, voxel_size_));
    std::vector<Eigen::Vector3d>& bucket = it->second;
    if (inserted) bucket.reserve(max_points_per_voxel_);
    if (static_cast<int>(bucket.size()) < max_points_per_voxel_) bucket.push_back(p);
  }
}

void VoxelHashMap::removeFar(const Eigen::Vector3d& origin, double max_distance) {
  const double max_d2 = max_distance * max_distance;
  std::erase_if(voxels_, [&](const auto& entry) { return (entry.second.front() - origin).squaredNorm() >= max_d2; });
}

std::pair<Eigen::Vector3d, double> VoxelHashMap::nearest(const Eigen::Vector3d& query) const {
  const Voxel home = voxelOf(query, voxel_size_);
  // Offset of the query inside its voxel, to bound the distance to each neighbouring voxel.
  const Eigen::Vector3d low = query - home.cast<double>() * voxel_size_;
  const Eigen::Vector3d high = Eigen::Vector3d::Constant(voxel_size_) - low;
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_d2 = std::numeric_limits<double>::infinity();
  const auto scan = [&](const Voxel& voxel) {
    const auto it = voxels_.find(voxel);
    if (it == voxels_.end()) return;
    for (const auto& p : it->second) {
      const double d2 = (p - query).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = p;
      }
    }
  };
  // The home voxel first: its best match usually rules out most neighbours without a lookup.
  scan(home);
  for (int dx = -1; dx <= 1; ++dx) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dz = -1; dz <= 1; ++dz) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Eigen::Vector3i offset(dx, dy, dz);
        double bound2 = 0.0;
        for (int a = 0; a < 3; ++a) {
          const double gap = offset[a] < 0 ? low[a] : (offset[a] > 0 ? high[a] : 0.0);
          bound2 += gap * gap;
        }
        if (bound2 < best_d2) scan(home + offset);
      }
    }
  }
  return {best, best_d2};
}

std::vector<Eigen::Vector3d> VoxelHashMap::points() const {
  std::vector<Eigen::Vector3d> all;
  for (const auto& [voxel, bucket] : voxels_) all.insert(all.end(), bucket.begin(), bucket.end());
  return all;
}

}  // namespace lightloc::slam
