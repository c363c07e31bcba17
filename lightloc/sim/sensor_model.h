// Spinning LiDAR models: beam elevation tables, azimuth resolution per rotation rate and the
// error model (range limit, range noise, dropout) of HDL-32E, HDL-64E and Ouster OS0-64.
#pragma once

#include "lightloc/sim/scene_config.h"

#include <string>
#include <vector>

namespace lightloc::data::sim {

struct SensorModel {
  std::string name;                    // "hdl32", "hdl64", "os0-64": the manifest's sensor name
  std::vector<double> elevations_deg;  // one per beam, lowest first
  int azimuth_steps = 0;               // firings per revolution at the chosen rate
  int rate_hz = 10;
  double range_min_m = 1.0;     // closer returns are dropped (the sensor's own blind zone)
  double range_max_m = 100.0;   // returns from bright targets up to here
  double range_noise_m = 0.02;  // 1-sigma Gaussian range error
  double dropout = 0.02;        // probability of losing a return even at short range
};

// The data-sheet model for `config.model` at `config.rate_hz`, with the config's overrides applied.
// Throws InputError for an unknown model or rate.
SensorModel makeSensorModel(const SensorConfig& config);

}  // namespace lightloc::data::sim
