// Where and when a drive scans: its route resampled by distance over the simulated stretch,
// with sensor poses standing on the simulated road.
#pragma once

#include "lightloc/sim/arc_path.h"
#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/street_layout.h"

#include <Eigen/Geometry>

#include <limits>
#include <vector>

namespace lightloc::data::sim {

struct PlannedFrame {
  Eigen::Isometry3d sensor_to_world = Eigen::Isometry3d::Identity();  // in the shifted simulation frame
  double time_s = 0.0;     // seconds since the drive's first frame, strictly increasing
  double station_m = 0.0;  // arc length of the frame on the reference route
};

struct DrivePlan {
  DriveConfig config;
  std::vector<PlannedFrame> frames;
};

// Samples `path` (the drive's own route, shifted like the world) every config.frame_spacing_m,
// shifted config.lateral_offset_m to the left, follows each pass of those samples along the
// reference route (in its direction of travel, station by station, so that a place the route
// visits twice is not confused with the other visit) and keeps the longest continuous run whose
// stations lie in [s_first, s_last]; at most `max_frames` of it. The sensor looks along the path,
// `sensor_height_m` above the simulated ground. Throws InputError naming `where` when the drive
// never passes the stretch.
DrivePlan planDrive(const DriveConfig& config, const ArcPath& path, const StreetLayout& layout, double s_first,
                    double s_last, double sensor_height_m, size_t max_frames, const std::string& where);

}  // namespace lightloc::data::sim
