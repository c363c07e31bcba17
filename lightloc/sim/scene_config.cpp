// Scene JSON parsing: every error names the scene file and the field ("scene.json: drives[1].route.file").
#include "lightloc/sim/scene_config.h"

#include "base/env.h"
#include "base/error.h"
#include "lightloc/data/json_fields.h"

namespace lightloc::data::sim {

namespace {

using nlohmann::json;

// A number that must lie in [lo, hi]; `where` already names the file and the object.
double numberInRange(const json& object, const char* key, const std::string& where, double fallback, double lo,
                     double hi) {
  const double value = optionalNumber(object, key, where, fallback);
  if (value < lo || value > hi) {
    throw InputError(where + "." + key + ": " + std::to_string(value) + " is outside [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  }
  return value;
}

std::optional<double> optionalInRange(const json& object, const char* key, const std::string& where, double lo,
                                      double hi) {
  if (!object.contains(key)) return std::nullopt;
  return numberInRange(object, key, where, 0.0, lo, hi);
}

int integerInRange(const json& object, const char* key, const std::string& where, int fallback, int lo, int hi) {
  const std::optional<size_t> value = optionalIndex(object, key, where);
  if (!value) return fallback;
  if (*value < static_cast<size_t>(lo) || *value > static_cast<size_t>(hi)) {
    throw InputError(where + "." + key + ": " + std::to_string(*value) + " is outside [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  }
  return static_cast<int>(*value);
}

const json& objectOrEmpty(const json& parent, const char* key, const std::string& where) {
  static const json empty = json::object();
  if (!parent.contains(key)) return empty;
  if (!parent.at(key).is_object()) throw InputError(where + "." + key + ": must be a JSON object");
  return parent.at(key);
}

std::filesystem::path existingFile(const json& object, const char* key, const std::string& where,
                                   const std::filesystem::path& base_dir) {
  std::filesystem::path path = requireString(object, key, where);
  if (path.is_relative()) path = base_dir / path;
  path = path.lexically_normal();
  if (!std::filesystem::is_regular_file(path)) {
    throw InputError(where + "." + key + ": route file " + path.string() + " does not exist");
  }
  return path;
}

RouteSource parseRoute(const json& j, const std::string& where, const std::filesystem::path& base_dir) {
  checkKnownKeys(j, {"file", "format", "up_axis", "times_file", "height_m"}, where);
  RouteSource route;
  route.format = requireString(j, "format", where);
  if (route.format != "boreas_csv" && route.format != "kitti") {
    throw InputError(where + ".format: \"" + route.format + "\" is not one of boreas_csv, kitti");
  }
  route.file = existingFile(j, "file", where, base_dir);
  route.up_axis = optionalString(j, "up_axis", where, "z");
  if (route.up_axis != "z" && route.up_axis != "-y") {
    throw InputError(where + ".up_axis: \"" + route.up_axis + "\" is not one of z, -y");
  }
  if (j.contains("times_file")) route.times_file = existingFile(j, "times_file", where, base_dir);
  route.height_m = numberInRange(j, "height_m", where, route.height_m, 0.0, 10.0);
  return route;
}

DriveConfig parseDrive(const json& j, const std::string& where, const std::filesystem::path& base_dir) {
  checkKnownKeys(j, {"name", "route", "role", "frame_spacing_m", "lateral_offset_m"}, where);
  DriveConfig drive;
  drive.name = requireString(j, "name", where);
  if (drive.name.empty() || drive.name.find('/') != std::string::npos || drive.name == "." || drive.name == "..") {
    throw InputError(where + ".name: \"" + drive.name + "\" is not a valid folder name");
  }
  if (!j.contains("route")) throw InputError(where + ".route: missing required field");
  drive.route = parseRoute(j.at("route"), where + ".route", base_dir);
  drive.role = requireString(j, "role", where);
  if (drive.role != "train" && drive.role != "test") {
    throw InputError(where + ".role: \"" + drive.role + "\" is not one of train, test");
  }
  drive.frame_spacing_m = numberInRange(j, "frame_spacing_m", where, drive.frame_spacing_m, 0.1, 100.0);
  drive.lateral_offset_m = numberInRange(j, "lateral_offset_m", where, drive.lateral_offset_m, -5.0, 5.0);
  return drive;
}

StreetConfig parseStreet(const json& j, const std::string& where) {
  checkKnownKeys(j,
                 {"lane_width_m", "lanes_per_side", "ego_lane", "parking_width_m", "curb_height_m", "sidewalk_width_m",
                  "building_setback_m", "ground_roughness_m", "corridor_half_width_m"},
                 where);
  StreetConfig s;
  s.lane_width_m = numberInRange(j, "lane_width_m", where, s.lane_width_m, 2.0, 6.0);
  s.lanes_per_side = integerInRange(j, "lanes_per_side", where, s.lanes_per_side, 1, 4);
  s.ego_lane = integerInRange(j, "ego_lane", where, s.ego_lane, 0, s.lanes_per_side - 1);
  s.parking_width_m = numberInRange(j, "parking_width_m", where, s.parking_width_m, 0.0, 5.0);
  s.curb_height_m = numberInRange(j, "curb_height_m", where, s.curb_height_m, 0.0, 0.5);
  s.sidewalk_width_m = numberInRange(j, "sidewalk_width_m", where, s.sidewalk_width_m, 0.5, 10.0);
  s.building_setback_m = numberInRange(j, "building_setback_m", where, s.building_setback_m, 0.0, 30.0);
  s.ground_roughness_m = numberInRange(j, "ground_roughness_m", where, s.ground_roughness_m, 0.0, 3.0);
  s.corridor_half_width_m = numberInRange(j, "corridor_half_width_m", where, s.corridor_half_width_m, 20.0, 200.0);
  return s;
}

DensityConfig parseDensity(const json& j, const std::string& where) {
  checkKnownKeys(j,
                 {"buildings_per_100m", "poles_per_100m", "signs_per_100m", "trees_per_100m", "parked_car_occupancy",
                  "moving_cars_per_km", "pedestrians_per_100m", "leaf_clusters_per_m3"},
                 where);
  DensityConfig d;
  d.buildings_per_100m = numberInRange(j, "buildings_per_100m", where, d.buildings_per_100m, 0.0, 20.0);
  d.poles_per_100m = numberInRange(j, "poles_per_100m", where, d.poles_per_100m, 0.0, 20.0);
  d.signs_per_100m = numberInRange(j, "signs_per_100m", where, d.signs_per_100m, 0.0, 20.0);
  d.trees_per_100m = numberInRange(j, "trees_per_100m", where, d.trees_per_100m, 0.0, 30.0);
  d.parked_car_occupancy = numberInRange(j, "parked_car_occupancy", where, d.parked_car_occupancy, 0.0, 1.0);
  d.moving_cars_per_km = numberInRange(j, "moving_cars_per_km", where, d.moving_cars_per_km, 0.0, 200.0);
  d.pedestrians_per_100m = numberInRange(j, "pedestrians_per_100m", where, d.pedestrians_per_100m, 0.0, 30.0);
  d.leaf_clusters_per_m3 = numberInRange(j, "leaf_clusters_per_m3", where, d.leaf_clusters_per_m3, 0.0, 20.0);
  return d;
}

ChangeConfig parseChanges(const json& j, const std::string& where) {
  checkKnownKeys(j, {"parked_cars_moved", "foliage_changed"}, where);
  ChangeConfig c;
  c.parked_cars_moved = numberInRange(j, "parked_cars_moved", where, c.parked_cars_moved, 0.0, 1.0);
  c.foliage_changed = numberInRange(j, "foliage_changed", where, c.foliage_changed, 0.0, 1.0);
  return c;
}

SensorConfig parseSensor(const json& j, const std::string& where) {
  checkKnownKeys(j, {"model", "rate_hz", "height_m", "range_max_m", "range_noise_m", "dropout"}, where);
  SensorConfig s;
  s.model = optionalString(j, "model", where, s.model);
  if (s.model != "hdl32" && s.model != "hdl64" && s.model != "os0-64") {
    throw InputError(where + ".model: \"" + s.model + "\" is not one of hdl32, hdl64, os0-64");
  }
  s.rate_hz = integerInRange(j, "rate_hz", where, s.rate_hz, 10, 20);
  if (s.rate_hz != 10 && s.rate_hz != 20) throw InputError(where + ".rate_hz: must be 10 or 20");
  s.height_m = numberInRange(j, "height_m", where, s.height_m, 0.3, 5.0);
  s.range_max_m = optionalInRange(j, "range_max_m", where, 5.0, 300.0);
  s.range_noise_m = optionalInRange(j, "range_noise_m", where, 0.0, 1.0);
  s.dropout = optionalInRange(j, "dropout", where, 0.0, 0.9);
  return s;
}

}  // namespace

SceneConfig loadSceneConfig(const std::filesystem::path& file) {
  const json root = readJsonFile(file);
  const std::string where = file.string() + ": scene";
  checkKnownKeys(root, {"name", "seed", "drives", "stretch", "street", "density", "changes", "sensor"}, where);
  const std::filesystem::path base_dir = std::filesystem::absolute(file).parent_path();

  SceneConfig scene;
  scene.file = std::filesystem::absolute(file);
  scene.name = requireString(root, "name", where);
  scene.seed = optionalIndex(root, "seed", where).value_or(scene.seed);
  if (!root.contains("drives") || !root.at("drives").is_array() || root.at("drives").empty()) {
    throw InputError(where + ".drives: must be a non-empty array of drives");
  }
  for (size_t i = 0; i < root.at("drives").size(); ++i) {
    scene.drives.push_back(parseDrive(root.at("drives")[i], where + ".drives[" + std::to_string(i) + "]", base_dir));
    for (size_t k = 0; k < i; ++k) {
      if (scene.drives[k].name == scene.drives[i].name) {
        throw InputError(where + ".drives[" + std::to_string(i) + "].name: \"" + scene.drives[i].name +
                         "\" is used twice");
      }
    }
  }
  const json& stretch = objectOrEmpty(root, "stretch", where);
  checkKnownKeys(stretch, {"start_m", "length_m"}, where + ".stretch");
  scene.stretch.start_m = numberInRange(stretch, "start_m", where + ".stretch", 0.0, 0.0, 1e6);
  scene.stretch.length_m = numberInRange(stretch, "length_m", where + ".stretch", 1000.0, 10.0, 1e5);
  scene.street = parseStreet(objectOrEmpty(root, "street", where), where + ".street");
  scene.density = parseDensity(objectOrEmpty(root, "density", where), where + ".density");
  scene.changes = parseChanges(objectOrEmpty(root, "changes", where), where + ".changes");
  scene.sensor = parseSensor(objectOrEmpty(root, "sensor", where), where + ".sensor");
  return scene;
}

std::filesystem::path defaultScenePath() {
  if (const auto dir = getEnv("LIGHTLOC_SCENES_DIR")) return std::filesystem::path(*dir) / "default.json";
  return std::filesystem::path(LIGHTLOC_SCENES_DIR) / "default.json";
}

}  // namespace lightloc::data::sim
