// Reading a route: the positions (and times) of a recorded drive from a Boreas Applanix CSV or a
// KITTI pose file, converted to a z-up frame.
#pragma once

#include "lightloc/sim/scene_config.h"

#include <Eigen/Core>

#include <vector>

namespace lightloc::data::sim {

// One recorded pose of a route: where the vehicle was (z up, metres; UTM for Boreas) and when.
struct RoutePoint {
  Eigen::Vector3d position;
  double time_s = 0.0;  // seconds since the route's first pose
};

// Reads every pose of `source.file`. KITTI poses in the camera frame (up_axis "-y": x right,
// y down, z forward) become x forward, y left, z up. Without times (a KITTI file and no
// times_file) the poses are timed at a nominal 10 m/s. Throws InputError naming the file and the
// line for unreadable rows, non-finite values, a times file of another length, or < 2 poses.
std::vector<RoutePoint> readRoute(const RouteSource& source);

}  // namespace lightloc::data::sim
