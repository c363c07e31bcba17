// Survey setup. The stretch is measured along the first drive's route; the world reaches one
// sensor range beyond it on both ends so that scans near the ends still see a full street.
#include "lightloc/sim/simulation.h"

#include "base/error.h"
#include "lightloc/data/warnings.h"
#include "lightloc/sim/route_check.h"

#include <cmath>
#include <cstdio>
#include <limits>

namespace lightloc::data::sim {

namespace {

// Below this a drive probably followed another street or pass than the stretch.
constexpr double kMinCovered = 0.5;
// Fewer test frames make a localization score mostly noise.
constexpr size_t kMinTestFrames = 10;

std::vector<RoutePoint> shifted(std::vector<RoutePoint> points, const Eigen::Vector3d& origin) {
  for (RoutePoint& p : points) p.position -= origin;
  return points;
}

}  // namespace

Simulation::Simulation(const SceneConfig& scene, const SimulationOptions& options)
    : scene_(scene), options_(options), sensor_(makeSensorModel(scene.sensor)) {
  const std::string where = scene.file.string() + ": scene";
  std::vector<std::vector<RoutePoint>> routes;
  for (const DriveConfig& drive : scene.drives) routes.push_back(readRoute(drive.route));
  // Checked before anything else so that whatever a wrong axis breaks later carries the fix.
  std::string axis_hint;
  for (size_t i = 0; i < routes.size(); ++i) {
    const double first = i == 0 ? scene.stretch.start_m : 0.0;
    const double last = i == 0 ? first + scene.stretch.length_m : std::numeric_limits<double>::infinity();
    const std::string warning = upAxisWarning(scene.drives[i].route, routeExtent(routes[i], first, last),
                                              where + ".drives[" + std::to_string(i) + "].route");
    if (warning.empty()) continue;
    addWarning(warning);
    if (axis_hint.empty()) axis_hint = warning;
  }
  try {
    build(routes, where);
  } catch (const InputError& e) {
    if (axis_hint.empty()) throw;
    throw InputError(std::string(e.what()) + "\n  (probably because " + axis_hint + ")");
  }
  checkDrives(where);
  device_ = std::make_unique<EmbreeDevice>(options.threads);
}

void Simulation::build(const std::vector<std::vector<RoutePoint>>& routes, const std::string& where) {
  const ArcPath raw_reference(routes[0]);
  s_first_ = scene_.stretch.start_m;
  s_last_ = std::min(raw_reference.length(), s_first_ + scene_.stretch.length_m);
  if (s_first_ + 10.0 > raw_reference.length()) {
    throw InputError(where + ".stretch.start_m: " + std::to_string(s_first_) + " m is beyond the " +
                     std::to_string(raw_reference.length()) + " m of " + scene_.drives[0].route.file.string());
  }
  // Centre on the stretch, rounded to whole metres so that the offset is exact in any format.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (double s = s_first_; s <= s_last_; s += 5.0, ++count) sum += raw_reference.position(s);
  origin_ = (sum / count).array().round().matrix();

  const double margin = sensor_.range_max_m + 10.0;
  world_begin_ = std::max(0.0, s_first_ - margin);
  world_end_ = std::min(raw_reference.length(), s_last_ + margin);
  layout_ = std::make_unique<StreetLayout>(ArcPath(shifted(routes[0], origin_)), scene_.drives[0].route.height_m,
                                           scene_.street, scene_.seed);
  world_ = std::make_unique<World>(*layout_, scene_.density, scene_.changes, world_begin_, world_end_, scene_.seed);
  for (size_t i = 0; i < scene_.drives.size(); ++i) {
    const ArcPath path = i == 0 ? layout_->reference() : ArcPath(shifted(routes[i], origin_));
    drives_.push_back(planDrive(scene_.drives[i], path, *layout_, s_first_, s_last_, scene_.sensor.height_m,
                                options_.max_frames, where + ".drives[" + std::to_string(i) + "]"));
  }
}

void Simulation::checkDrives(const std::string& where) {
  for (size_t i = 0; i < drives_.size(); ++i) {
    const DrivePlan& drive = drives_[i];
    const std::string field = where + ".drives[" + std::to_string(i) + "]";
    char stations[160];
    std::snprintf(stations, sizeof(stations), "%zu frames, stations %.1f..%.1f m of the stretch %.1f..%.1f m",
                  drive.frames.size(), drive.frames.front().station_m, drive.frames.back().station_m, s_first_,
                  s_last_);
    // A drive cut by max_frames is short on purpose.
    const bool capped = drive.frames.size() >= options_.max_frames;
    if (!capped && coveredFraction(i) < kMinCovered) {
      addWarning(field + ": drive \"" + drive.config.name + "\" covers only " +
                 std::to_string(static_cast<int>(std::lround(100.0 * coveredFraction(i)))) + " % of the stretch (" +
                 stations + ")");
    }
    if (drive.config.role == "test" && drive.frames.size() < kMinTestFrames && options_.max_frames >= kMinTestFrames) {
      throw InputError(
          field + ": test drive \"" + drive.config.name + "\" has only " + stations + "; a test split needs at least " +
          std::to_string(kMinTestFrames) +
          " frames (check its route, frame_spacing_m and lateral_offset_m, or ask for fewer with --frames)");
    }
  }
}

double Simulation::coveredFraction(size_t drive) const {
  const std::vector<PlannedFrame>& frames = drives_.at(drive).frames;
  return s_last_ > s_first_ ? (frames.back().station_m - frames.front().station_m) / (s_last_ - s_first_) : 1.0;
}

void Simulation::addWarning(const std::string& message) {
  warnings_.push_back(message);
  warn(message);
}

Eigen::Isometry3d Simulation::routeFramePose(size_t drive, size_t frame) const {
  Eigen::Isometry3d pose = drives_.at(drive).frames.at(frame).sensor_to_world;
  pose.translation() += origin_;
  return pose;
}

DriveScanner::DriveScanner(const Simulation& simulation, size_t drive)
    : simulation_(simulation),
      drive_(drive),
      static_scene_(simulation.device(), simulation.world().staticMesh(static_cast<int>(drive))),
      traffic_(simulation.layout(), simulation.scene().density, simulation.worldBegin(), simulation.worldEnd(),
               simulation.scene().seed, static_cast<int>(drive)),
      scanner_(simulation.sensor(), simulation.scene().seed, simulation.threads()) {}

std::vector<float> DriveScanner::scan(size_t frame) const {
  const PlannedFrame& planned = simulation_.drives().at(drive_).frames.at(frame);
  const TriangleMesh movers =
      traffic_.meshAt(planned.time_s, planned.sensor_to_world.translation(), simulation_.sensor().range_max_m + 10.0);
  const EmbreeScene dynamic_scene(simulation_.device(), movers);
  return scanner_.scan(static_scene_, &dynamic_scene, planned.sensor_to_world,
                       static_cast<uint64_t>(drive_) << 32 | frame);
}

}  // namespace lightloc::data::sim
