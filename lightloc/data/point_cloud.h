// One LiDAR scan in the sensor frame: x, y, z in metres and intensity, all float32
// (sensor-frame coordinates are small, so float32 loses nothing; world poses stay double).
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <filesystem>
#include <vector>

namespace lightloc::data {

// Points of one scan, in file order; non-finite points were dropped and counted.
struct PointCloud {
  std::vector<Eigen::Vector4f> points;  // x, y, z, intensity
  size_t dropped_nonfinite = 0;         // points with a NaN or infinite x, y, z or intensity, left out
};

// Appends a point unless one of its values is NaN or infinite, in which case it is only counted.
inline void addPoint(PointCloud& cloud, float x, float y, float z, float intensity) {
  const Eigen::Vector4f p(x, y, z, intensity);
  if (p.allFinite()) {
    cloud.points.push_back(p);
  } else {
    ++cloud.dropped_nonfinite;
  }
}

// Final check every reader applies: throws InputError naming `file` for a scan with no usable point,
// and warns (see warnings.h) with the count when non-finite points were dropped.
PointCloud finishScan(PointCloud cloud, const std::filesystem::path& file);

}  // namespace lightloc::data
