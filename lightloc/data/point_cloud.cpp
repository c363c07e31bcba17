// The checks shared by every point-file reader.
#include "lightloc/data/point_cloud.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"

#include <string>

namespace lightloc::data {

PointCloud finishScan(PointCloud cloud, const std::filesystem::path& file) {
  const std::string far = std::to_string(cloud.dropped_far) + " points farther than " +
                          std::to_string(static_cast<int>(kMaxPointCoordinate)) + " m from the sensor on an axis";
  if (cloud.points.empty()) {
    if (cloud.dropped_far > 0) {
      throw InputError(file.string() + ": empty scan: all " + std::to_string(cloud.read()) + " points dropped (" +
                       std::to_string(cloud.dropped_nonfinite) + " NaN or infinite, " + far + ")");
    }
    if (cloud.dropped_nonfinite > 0) {
      throw InputError(file.string() + ": empty scan: all " + std::to_string(cloud.dropped_nonfinite) +
                       " points are NaN or infinite");
    }
    throw InputError(file.string() + ": empty scan (0 points)");
  }
  if (cloud.dropped_nonfinite > 0) {
    warn(file.string() + ": dropped " + std::to_string(cloud.dropped_nonfinite) + " NaN/infinite points of " +
         std::to_string(cloud.read()));
  }
  if (cloud.dropped_far > 0) warn(file.string() + ": dropped " + far + " (of " + std::to_string(cloud.read()) + ")");
  return cloud;
}

}  // namespace lightloc::data
