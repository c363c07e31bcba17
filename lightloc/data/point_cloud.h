// One LiDAR scan in the sensor frame: x, y, z in metres and intensity, all float32
// (sensor-frame coordinates are small, so float32 loses nothing; world poses stay double).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <vector>

namespace lightloc::data {

// The largest |x|, |y| or |z| a scan point may have, in metres from the sensor. Far beyond any
// LiDAR's range, and inside the voxel grid's packable range (+-32767 voxels) for every voxel size
// of 0.031 m and more: one stray point must not make a whole frame (or batch) unusable.
constexpr float kMaxPointCoordinate = 1000.0f;

// Points of one scan, in file order; non-finite and far points were dropped and counted.
struct PointCloud {
  std::vector<Eigen::Vector4f> points;  // x, y, z, intensity
  size_t dropped_nonfinite = 0;         // points with a NaN or infinite x, y, z or intensity, left out
  size_t dropped_far = 0;               // finite points with |x|, |y| or |z| > kMaxPointCoordinate, left out

  // Points read from the file, kept or not.
  size_t read() const { return points.size() + dropped_nonfinite + dropped_far; }
};

// Appends a point unless one of its values is NaN or infinite or it lies beyond
// kMaxPointCoordinate, in which case it is only counted.
inline void addPoint(PointCloud& cloud, float x, float y, float z, float intensity) {
  const Eigen::Vector4f p(x, y, z, intensity);
  if (!p.allFinite()) {
    ++cloud.dropped_nonfinite;
  } else if (p.head<3>().cwiseAbs().maxCoeff() > kMaxPointCoordinate) {
    ++cloud.dropped_far;
  } else {
    cloud.points.push_back(p);
  }
}

// Final check every reader applies: throws InputError naming `file` for a scan with no usable point,
// and warns (see warnings.h) with the counts when non-finite or far points were dropped.
PointCloud finishScan(PointCloud cloud, const std::filesystem::path& file);

}  // namespace lightloc::data
