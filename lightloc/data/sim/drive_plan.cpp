// Drive sampling by distance, so that standstills (traffic lights) do not pile up frames.
#include "lightloc/data/sim/drive_plan.h"

#include "runtime/error.h"

#include <algorithm>

namespace lightloc::data::sim {

namespace {

// A sample farther than this from the reference route is on another street.
constexpr double kMaxOffRouteM = 15.0;
constexpr double kMinFrameGapS = 1e-3;

Eigen::Isometry3d levelPose(const Eigen::Vector3d& position, const Eigen::Vector3d& forward) {
  const Eigen::Vector3d x = forward.normalized();
  const Eigen::Vector3d y = Eigen::Vector3d::UnitZ().cross(x).normalized();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() << x, y, x.cross(y);
  pose.translation() = position;
  return pose;
}

}  // namespace

DrivePlan planDrive(const DriveConfig& config, const ArcPath& path, const StreetLayout& layout, double s_first,
                    double s_last, double sensor_height_m, size_t max_frames, const std::string& where) {
  DrivePlan plan{config, {}};
  bool started = false;
  for (double u = 0.0; u <= path.length() && plan.frames.size() < max_frames; u += config.frame_spacing_m) {
    Eigen::Vector3d p = path.position(u) + config.lateral_offset_m * path.left(u);
    const PathProjection on_reference = layout.reference().project(p.head<2>());
    const bool inside = on_reference.s >= s_first && on_reference.s <= s_last && on_reference.distance < kMaxOffRouteM;
    if (!inside) {
      if (started) break;
      continue;
    }
    started = true;
    p.z() = layout.groundHeight(p.head<2>()) + sensor_height_m;
    PlannedFrame frame;
    frame.sensor_to_world = levelPose(p, path.tangent(u));
    frame.time_s = path.time(u);
    frame.station_m = on_reference.s;
    plan.frames.push_back(frame);
  }
  if (plan.frames.empty()) {
    throw InputError(where + ": drive \"" + config.name + "\" (" + config.route.file.string() +
                     ") never passes the stretch " + std::to_string(s_first) + ".." + std::to_string(s_last) +
                     " m of the first drive's route");
  }
  const double t0 = plan.frames.front().time_s;
  for (size_t i = 0; i < plan.frames.size(); ++i) {
    double t = plan.frames[i].time_s - t0;
    if (i > 0) t = std::max(t, plan.frames[i - 1].time_s + kMinFrameGapS);
    plan.frames[i].time_s = t;
  }
  return plan;
}

}  // namespace lightloc::data::sim
