// A whole simulated survey: routes loaded and centred, the world built along the first drive,
// every drive planned; DriveScanner then scans one drive's frames.
#pragma once

#include "lightloc/sim/drive_plan.h"
#include "lightloc/sim/embree_scene.h"
#include "lightloc/sim/lidar_scanner.h"
#include "lightloc/sim/scene_config.h"
#include "lightloc/sim/sensor_model.h"
#include "lightloc/sim/street_layout.h"
#include "lightloc/sim/traffic.h"
#include "lightloc/sim/world.h"

#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace lightloc::data::sim {

struct SimulationOptions {
  size_t max_frames = std::numeric_limits<size_t>::max();  // per drive
  int threads = 2;                                         // scan workers (and Embree build threads)
};

class Simulation {
 public:
  // Reads the routes, picks the stretch, builds the world and plans the drives. Throws InputError
  // naming the scene file and the field for a stretch outside the route, a drive that misses it,
  // or a test drive of fewer than 10 frames (unless options.max_frames asked for fewer).
  Simulation(const SceneConfig& scene, const SimulationOptions& options);

  const SceneConfig& scene() const { return scene_; }
  const SensorModel& sensor() const { return sensor_; }
  const StreetLayout& layout() const { return *layout_; }
  const World& world() const { return *world_; }
  const std::vector<DrivePlan>& drives() const { return drives_; }
  // What looked wrong but was simulated (an implausible up axis, a drive covering under half the
  // stretch); each was also reported through data::warn.
  const std::vector<std::string>& warnings() const { return warnings_; }
  // The simulated stretch as arc length on the first drive's route (the end clipped to the route).
  double stretchFirst() const { return s_first_; }
  double stretchLast() const { return s_last_; }
  const EmbreeDevice& device() const { return *device_; }
  int threads() const { return options_.threads; }
  // The route-frame position of the simulation frame's origin (the world is built around it so
  // that float32 geometry stays precise even for UTM-sized routes).
  const Eigen::Vector3d& origin() const { return origin_; }
  // Frame `frame` of drive `drive` as a sensor-to-world pose in the route's own frame (double).
  Eigen::Isometry3d routeFramePose(size_t drive, size_t frame) const;
  // The arc-length range of the reference route the world covers.
  double worldBegin() const { return world_begin_; }
  double worldEnd() const { return world_end_; }
  // The part of the stretch drive `drive` covers, from its first to its last frame (0..1).
  double coveredFraction(size_t drive) const;

 private:
  void build(const std::vector<std::vector<RoutePoint>>& routes, const std::string& where);
  void checkDrives(const std::string& where);
  void addWarning(const std::string& message);

  SceneConfig scene_;
  SimulationOptions options_;
  SensorModel sensor_;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double world_begin_ = 0.0, world_end_ = 0.0;
  double s_first_ = 0.0, s_last_ = 0.0;
  std::vector<std::string> warnings_;
  std::unique_ptr<StreetLayout> layout_;
  std::unique_ptr<World> world_;
  std::vector<DrivePlan> drives_;
  std::unique_ptr<EmbreeDevice> device_;
};

// Scans the frames of one drive: owns that drive's static BVH and its traffic.
class DriveScanner {
 public:
  // Builds the BVH of the world as drive `drive` sees it (the expensive step, done once).
  DriveScanner(const Simulation& simulation, size_t drive);

  // The points (x, y, z, intensity, sensor frame) of frame `frame`; deterministic in the scene seed.
  std::vector<float> scan(size_t frame) const;

 private:
  const Simulation& simulation_;
  size_t drive_;
  EmbreeScene static_scene_;
  Traffic traffic_;
  LidarScanner scanner_;
};

}  // namespace lightloc::data::sim
