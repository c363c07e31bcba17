// Survey setup. The stretch is measured along the first drive's route; the world reaches one
// sensor range beyond it on both ends so that scans near the ends still see a full street.
#include "lightloc/data/sim/simulation.h"

#include "runtime/error.h"

#include <cmath>

namespace lightloc::data::sim {

namespace {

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

  const ArcPath raw_reference(routes[0]);
  const double s_first = scene.stretch.start_m;
  const double s_last = std::min(raw_reference.length(), s_first + scene.stretch.length_m);
  if (s_first + 10.0 > raw_reference.length()) {
    throw InputError(where + ".stretch.start_m: " + std::to_string(s_first) + " m is beyond the " +
                     std::to_string(raw_reference.length()) + " m of " + scene.drives[0].route.file.string());
  }
  // Centre on the stretch, rounded to whole metres so that the offset is exact in any format.
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  for (double s = s_first; s <= s_last; s += 5.0, ++count) sum += raw_reference.position(s);
  origin_ = (sum / count).array().round().matrix();

  const double margin = sensor_.range_max_m + 10.0;
  world_begin_ = std::max(0.0, s_first - margin);
  world_end_ = std::min(raw_reference.length(), s_last + margin);
  layout_ = std::make_unique<StreetLayout>(ArcPath(shifted(routes[0], origin_)), scene.drives[0].route.height_m,
                                           scene.street, scene.seed);
  world_ = std::make_unique<World>(*layout_, scene.density, scene.changes, world_begin_, world_end_, scene.seed);
  for (size_t i = 0; i < scene.drives.size(); ++i) {
    const ArcPath path = i == 0 ? layout_->reference() : ArcPath(shifted(routes[i], origin_));
    drives_.push_back(planDrive(scene.drives[i], path, *layout_, s_first, s_last, scene.sensor.height_m,
                                options.max_frames, where + ".drives[" + std::to_string(i) + "]"));
  }
  device_ = std::make_unique<EmbreeDevice>(options.threads);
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
