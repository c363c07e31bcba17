// One revolution of a spinning LiDAR against Embree scenes: rays per beam and azimuth step,
// closest hits, then the sensor's range limit, range noise, dropout and intensity.
#pragma once

#include "lightloc/sim/embree_scene.h"
#include "lightloc/sim/sensor_model.h"

#include <Eigen/Geometry>

#include <cstdint>
#include <vector>

namespace lightloc::data::sim {

class LidarScanner {
 public:
  // `threads` workers split each scan into blocks of azimuth columns.
  LidarScanner(SensorModel model, uint64_t seed, int threads);

  // Scans from `sensor_to_world` (in the scenes' frame). Returns x, y, z, intensity per point in
  // the sensor frame, ordered by azimuth step then beam. All randomness is keyed by
  // (seed, frame_key, ray), so the result does not depend on the thread count. `dynamic` may be null.
  std::vector<float> scan(const EmbreeScene& scene, const EmbreeScene* dynamic,
                          const Eigen::Isometry3d& sensor_to_world, uint64_t frame_key) const;

  const SensorModel& model() const { return model_; }
  size_t raysPerScan() const { return model_.elevations_deg.size() * static_cast<size_t>(model_.azimuth_steps); }

 private:
  // Fills `out` (4 floats per ray, NaN x when no return) for azimuth columns [first, last).
  void scanColumns(const EmbreeScene& scene, const EmbreeScene* dynamic, const Eigen::Isometry3d& pose,
                   uint64_t frame_key, double phase, int first, int last, std::vector<float>& out) const;

  SensorModel model_;
  uint64_t seed_;
  int threads_;
  std::vector<double> cos_elevation_, sin_elevation_;
};

}  // namespace lightloc::data::sim
