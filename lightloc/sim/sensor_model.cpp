// Beam tables from the manufacturers' manuals. HDL-32E: 32 beams evenly spread over
// -30.67..+10.67 deg. HDL-64E S2: an upper block of 32 beams from +2 to -8.33 deg (1/3 deg apart)
// and a lower block of 32 from -8.83 to -24.33 deg (1/2 deg apart). OS0-64: 64 beams evenly over
// the 90 deg field of view (+-45 deg).
#include "lightloc/sim/sensor_model.h"

#include "base/error.h"

namespace lightloc::data::sim {

namespace {

std::vector<double> evenBeams(int count, double lowest_deg, double highest_deg) {
  std::vector<double> elevations(count);
  for (int i = 0; i < count; ++i) elevations[i] = lowest_deg + (highest_deg - lowest_deg) * i / (count - 1);
  return elevations;
}

std::vector<double> hdl64Beams() {
  std::vector<double> lower = evenBeams(32, -24.33, -8.83);
  const std::vector<double> upper = evenBeams(32, -8.33, 2.0);
  lower.insert(lower.end(), upper.begin(), upper.end());
  return lower;
}

}  // namespace

SensorModel makeSensorModel(const SensorConfig& config) {
  if (config.rate_hz != 10 && config.rate_hz != 20) {
    throw InputError("sensor.rate_hz: " + std::to_string(config.rate_hz) + " must be 10 or 20");
  }
  SensorModel model;
  model.name = config.model;
  model.rate_hz = config.rate_hz;
  const bool fast = config.rate_hz == 20;
  if (config.model == "hdl32") {
    // 1.39 M firings/s per 32 beams ~ 21,700 columns/s: 2170 per turn at 10 Hz.
    model.elevations_deg = evenBeams(32, -30.67, 10.67);
    model.azimuth_steps = fast ? 1085 : 2170;
    model.range_max_m = 100.0;
    model.range_noise_m = 0.02;
  } else if (config.model == "hdl64") {
    model.elevations_deg = hdl64Beams();
    model.azimuth_steps = fast ? 1042 : 2083;
    model.range_max_m = 120.0;
    model.range_noise_m = 0.02;
  } else if (config.model == "os0-64") {
    // Ouster modes 1024x10 and 1024x20 keep the column count; the OS0 is a short-range sensor.
    model.elevations_deg = evenBeams(64, -45.0, 45.0);
    model.azimuth_steps = 1024;
    model.range_min_m = 0.5;
    model.range_max_m = 50.0;
    model.range_noise_m = 0.03;
  } else {
    throw InputError("sensor.model: \"" + config.model + "\" is not one of hdl32, hdl64, os0-64");
  }
  if (config.range_max_m) model.range_max_m = *config.range_max_m;
  if (config.range_noise_m) model.range_noise_m = *config.range_noise_m;
  if (config.dropout) model.dropout = *config.dropout;
  if (model.range_max_m <= model.range_min_m) {
    throw InputError("sensor.range_max_m: must exceed the minimum range " + std::to_string(model.range_min_m));
  }
  return model;
}

}  // namespace lightloc::data::sim
