// Route plausibility. Real roads stay under ~10 % grade over hundreds of metres, so their ground
// track is > 99 % of the 3-D path; the thresholds leave room for steep streets and GPS noise.
#include "lightloc/sim/route_check.h"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace lightloc::data::sim {

namespace {

constexpr double kMaxHeightRangeFraction = 0.10;
constexpr double kMinGroundFraction = 0.90;
constexpr double kMinCheckedGroundM = 20.0;  // shorter parts say nothing about the axis

}  // namespace

RouteExtent routeExtent(const std::vector<RoutePoint>& points, double s_first, double s_last) {
  RouteExtent extent;
  double travelled = 0.0;
  double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i > 0) {
      const Eigen::Vector3d step = points[i].position - points[i - 1].position;
      travelled += step.head<2>().norm();
      if (travelled > s_first && travelled - step.head<2>().norm() < s_last) {
        extent.ground_m += step.head<2>().norm();
        extent.path_m += step.norm();
      }
    }
    if (travelled >= s_first && travelled <= s_last) {
      z_min = std::min(z_min, points[i].position.z());
      z_max = std::max(z_max, points[i].position.z());
    }
    if (travelled > s_last) break;
  }
  if (z_max >= z_min) extent.height_range_m = z_max - z_min;
  return extent;
}

std::string upAxisWarning(const RouteSource& source, const RouteExtent& extent, const std::string& where) {
  if (source.format != "kitti" || extent.path_m < kMinCheckedGroundM) return {};
  const bool steep = extent.height_range_m > kMaxHeightRangeFraction * extent.ground_m;
  const bool short_ground = extent.ground_m < kMinGroundFraction * extent.path_m;
  if (!steep && !short_ground) return {};
  char numbers[256];
  std::snprintf(numbers, sizeof(numbers),
                "heights span %.0f m over %.0f m of ground path, which is %.0f %% of the %.0f m 3-D path",
                extent.height_range_m, extent.ground_m, 100.0 * extent.ground_m / extent.path_m, extent.path_m);
  const std::string fix = source.up_axis == "z"
                              ? "KITTI odometry poses are in the camera frame (x right, y down, z forward): set "
                                "\"up_axis\": \"-y\""
                              : "if the poses are z-up, set \"up_axis\": \"z\"";
  return where + ".up_axis: \"" + source.up_axis + "\" gives an implausible road for " + source.file.string() + " (" +
         numbers + "); " + fix;
}

}  // namespace lightloc::data::sim
