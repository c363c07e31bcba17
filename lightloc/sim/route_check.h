// Plausibility of a route read with the chosen up axis: KITTI odometry ground truth is in the
// camera frame (y down, z forward), and read as z-up it still parses, as a path that climbs
// hundreds of metres along a ground track much shorter than the drive.
#pragma once

#include "lightloc/sim/route_file.h"

#include <string>
#include <vector>

namespace lightloc::data::sim {

// The extent of part of a route: travel on the ground and in 3-D, and the span of heights.
struct RouteExtent {
  double ground_m = 0.0;
  double path_m = 0.0;
  double height_range_m = 0.0;
};

// The extent of `points` between `s_first` and `s_last` metres of ground travel from the first pose.
RouteExtent routeExtent(const std::vector<RoutePoint>& points, double s_first, double s_last);

// A warning naming `where` (the route's scene field) and the up axis to try when `extent` is not a
// road: heights spanning more than 10 % of the ground path, or a ground path under 90 % of the
// 3-D path. Empty when plausible or when the route is not a KITTI pose file.
std::string upAxisWarning(const RouteSource& source, const RouteExtent& extent, const std::string& where);

}  // namespace lightloc::data::sim
