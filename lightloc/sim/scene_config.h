// The scene definition read from JSON (schema in docs/simulator.md): which routes the drives
// follow, which stretch of them, the street cross-section, object densities, how the drives
// differ, and the sensor.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::data::sim {

// Where a drive's poses come from and how to read them.
struct RouteSource {
  std::filesystem::path file;                       // absolute once loaded
  std::string format;                               // "boreas_csv" or "kitti"
  std::string up_axis = "z";                        // kitti only: "z" (z up) or "-y" (KITTI camera frame, y down)
  std::optional<std::filesystem::path> times_file;  // kitti only: seconds per pose, one per line
  double height_m = 1.9;                            // height of the route's poses above the road surface
};

// One traversal of the street: its route, how often it scans and where it sits in the dataset.
struct DriveConfig {
  std::string name;  // folder name under --out
  RouteSource route;
  std::string role;               // "train" or "test"
  double frame_spacing_m = 2.0;   // distance between consecutive scans
  double lateral_offset_m = 0.0;  // shift to the left of the route (negative: right)
};

// The street cross-section, measured from the road centre line outward on each side.
struct StreetConfig {
  double lane_width_m = 3.5;
  int lanes_per_side = 2;
  int ego_lane = 0;              // lane the reference route drives in, 0 = next to the centre line
  double parking_width_m = 2.4;  // parking strip between the outer lane and the curb
  double curb_height_m = 0.15;
  double sidewalk_width_m = 3.0;
  double building_setback_m = 2.0;      // gap between sidewalk and facades
  double ground_roughness_m = 0.25;     // amplitude of the uneven terrain beyond the sidewalks
  double corridor_half_width_m = 60.0;  // how far from the road the world is built
};

// Expected numbers of objects; "per 100 m" counts are per side of the street.
struct DensityConfig {
  double buildings_per_100m = 7.0;
  double poles_per_100m = 3.0;
  double signs_per_100m = 1.5;
  double trees_per_100m = 4.0;
  double parked_car_occupancy = 0.5;  // fraction of parking slots holding a car
  double moving_cars_per_km = 25.0;   // both directions together
  double pedestrians_per_100m = 1.5;  // both sidewalks together
  double leaf_clusters_per_m3 = 2.5;  // canopy sparseness: lower lets more rays through
};

// How a drive differs from the first one beyond its own route and traffic.
struct ChangeConfig {
  double parked_cars_moved = 0.35;  // fraction of parking slots whose state is redrawn per drive
  double foliage_changed = 0.3;     // fraction of leaf clusters redrawn per drive
};

// The sensor and its error model; defaults come from the model's data sheet.
struct SensorConfig {
  std::string model = "hdl32";                                // "hdl32", "hdl64" or "os0-64"
  int rate_hz = 20;                                           // 10 or 20: fewer azimuth steps per turn at 20 Hz
  double height_m = 1.9;                                      // mounting height above the road
  std::optional<double> range_max_m, range_noise_m, dropout;  // overrides of the model defaults
};

// The stretch of the first drive's route to simulate (arc length from the route's first pose).
struct StretchConfig {
  double start_m = 0.0;
  double length_m = 1000.0;
};

struct SceneConfig {
  std::string name;
  std::filesystem::path file;       // the scene JSON this came from
  std::vector<DriveConfig> drives;  // drives[0] is the reference the world is built along
  StretchConfig stretch;
  StreetConfig street;
  DensityConfig density;
  ChangeConfig changes;
  SensorConfig sensor;
  uint64_t seed = 1;
};

// Reads and validates a scene JSON; relative route paths resolve against the scene file's folder.
// Throws InputError naming the file and the field for any missing, mistyped or unknown field and
// for a route file that does not exist.
SceneConfig loadSceneConfig(const std::filesystem::path& file);

// The shipped default scene (data/scenes/default.json in the source tree).
std::filesystem::path defaultScenePath();

}  // namespace lightloc::data::sim
