// The scene's surface map: the training scans laid into the world frame (mean-centred metres) and
// thinned to one point per cubic cell (the centroid of the cell's points). Localization refines a
// solved pose by aligning the scan to it (localize::refinePose): the stride-8 correspondences fix
// the place to about a metre; the raw surfaces fix it to a few centimetres. Stored in the model
// file as the tensor "map.points" (points x 3) and the metadata field "map" ({points, voxel_m}).
#pragma once

#include "ops/tensor/tensor_file.h"

#include <Eigen/Core>

#include <cstdint>
#include <string>
#include <unordered_map>

namespace lightloc::model {

class SceneMap {
 public:
  SceneMap() = default;
  // A map of `points` (3 x N, mean-centred metres) thinned with `voxel_m` cells. InputError for
  // a non-finite point or a cell size that is not positive and finite.
  SceneMap(Eigen::Matrix3Xf points, double voxel_m);

  bool empty() const { return points_.cols() == 0; }
  uint64_t size() const { return static_cast<uint64_t>(points_.cols()); }
  double voxel() const { return voxel_m_; }
  const Eigen::Matrix3Xf& points() const { return points_; }

  // Appends "map.points" and the metadata field "map" to `file` (nothing for an empty map).
  void appendTo(ops::TensorFile& file) const;
  // Reads what appendTo wrote; an empty map when the file has none (models made before maps).
  // InputError naming `source` for an inconsistent or non-finite map.
  static SceneMap read(const ops::TensorFile& file, const std::string& source);

 private:
  Eigen::Matrix3Xf points_;
  double voxel_m_ = 0.0;
};

// Accumulates scans into cells of `voxel_m` metres and makes the map of their centroids. Cells
// farther than about 500,000 cells from the origin are skipped (counted in skipped()).
class SceneMapBuilder {
 public:
  // InputError unless voxel_m is positive and finite.
  explicit SceneMapBuilder(double voxel_m);
  // Adds the columns of `points` (3 x N, mean-centred metres); non-finite columns are skipped.
  void add(const Eigen::Matrix3Xd& points);
  uint64_t cells() const { return cells_.size(); }
  uint64_t skipped() const { return skipped_; }
  // The map, cells in key order (deterministic whatever the insertion order).
  SceneMap finish() const;

 private:
  struct Cell {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    uint64_t count = 0;
  };
  double voxel_m_;
  std::unordered_map<uint64_t, Cell> cells_;
  uint64_t skipped_ = 0;
};

}  // namespace lightloc::model
