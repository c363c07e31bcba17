// nuScenes: one scene's LIDAR_TOP sweeps (*.pcd.bin, float32 x5), posed by chaining
// ego_pose (ego -> global) with calibrated_sensor (sensor -> ego) through sample_data.
#include "base/error.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/reader_support.h"
#include "lightloc/data/scan_files.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <unordered_set>

namespace lightloc::data {

namespace {

nlohmann::json readTable(const std::filesystem::path& dir, const char* table) {
  const auto file = dir / (std::string(table) + ".json");
  nlohmann::json rows = readJsonFile(file);
  if (!rows.is_array()) throw InputError(file.string() + ": must be a JSON array of records");
  return rows;
}

std::string rowWhere(const std::filesystem::path& dir, const char* table, size_t i) {
  return (dir / (std::string(table) + ".json")).string() + ": [" + std::to_string(i) + "]";
}

// translation [x, y, z] and rotation [w, x, y, z] of a nuScenes record as a pose.
Eigen::Isometry3d recordPose(const nlohmann::json& row, const std::string& where) {
  const auto t = optionalNumbers(row, "translation", where, 3);
  const auto q = optionalNumbers(row, "rotation", where, 4);
  if (!t) throw InputError(where + ".translation: missing required field");
  if (!q) throw InputError(where + ".rotation: missing required field");
  const Eigen::Quaterniond quaternion((*q)[0], (*q)[1], (*q)[2], (*q)[3]);
  if (std::abs(quaternion.norm() - 1.0) > 1e-2) throw InputError(where + ".rotation: not a unit quaternion");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = quaternion.normalized().toRotationMatrix();
  pose.translation() = Eigen::Vector3d((*t)[0], (*t)[1], (*t)[2]);
  return pose;
}

int64_t requireTimestamp(const nlohmann::json& row, const std::string& where) {
  if (!row.contains("timestamp") || !row.at("timestamp").is_number_integer()) {
    throw InputError(where + ".timestamp: missing or not an integer (microseconds)");
  }
  return row.at("timestamp").get<int64_t>();
}

}  // namespace

Sequence openNuscenesSequence(const SequenceSpec& spec) {
  const std::string where = optionsWhere(spec);
  checkKnownKeys(spec.options, {"version", "scene", "channel", "key_frames_only"}, where);
  const auto dir = spec.path / optionalString(spec.options, "version", where, "v1.0-mini");
  const std::string scene_name = requireString(spec.options, "scene", where);
  const std::string channel = optionalString(spec.options, "channel", where, "LIDAR_TOP");
  const bool key_frames_only = optionalBool(spec.options, "key_frames_only", where, true);

  std::string scene_token;
  const auto scenes = readTable(dir, "scene");
  for (size_t i = 0; i < scenes.size() && scene_token.empty(); ++i) {
    if (requireString(scenes[i], "name", rowWhere(dir, "scene", i)) == scene_name) {
      scene_token = requireString(scenes[i], "token", rowWhere(dir, "scene", i));
    }
  }
  if (scene_token.empty()) throw InputError((dir / "scene.json").string() + ": no scene named \"" + scene_name + "\"");

  std::unordered_set<std::string> samples;
  const auto sample_rows = readTable(dir, "sample");
  for (size_t i = 0; i < sample_rows.size(); ++i) {
    if (requireString(sample_rows[i], "scene_token", rowWhere(dir, "sample", i)) == scene_token) {
      samples.insert(requireString(sample_rows[i], "token", rowWhere(dir, "sample", i)));
    }
  }
  std::unordered_set<std::string> sensors;
  const auto sensor_rows = readTable(dir, "sensor");
  for (size_t i = 0; i < sensor_rows.size(); ++i) {
    if (requireString(sensor_rows[i], "channel", rowWhere(dir, "sensor", i)) == channel) {
      sensors.insert(requireString(sensor_rows[i], "token", rowWhere(dir, "sensor", i)));
    }
  }
  if (sensors.empty()) throw InputError((dir / "sensor.json").string() + ": no sensor with channel " + channel);
  std::unordered_map<std::string, Eigen::Isometry3d> sensor_to_ego;
  const auto calib_rows = readTable(dir, "calibrated_sensor");
  for (size_t i = 0; i < calib_rows.size(); ++i) {
    const std::string w = rowWhere(dir, "calibrated_sensor", i);
    if (sensors.count(requireString(calib_rows[i], "sensor_token", w))) {
      sensor_to_ego.emplace(requireString(calib_rows[i], "token", w), recordPose(calib_rows[i], w));
    }
  }

  struct Sweep {
    int64_t timestamp;
    std::string ego_pose_token, calib_token, filename;
  };
  std::vector<Sweep> sweeps;
  const auto data_rows = readTable(dir, "sample_data");
  for (size_t i = 0; i < data_rows.size(); ++i) {
    const std::string w = rowWhere(dir, "sample_data", i);
    const auto& row = data_rows[i];
    if (!samples.count(requireString(row, "sample_token", w))) continue;
    const std::string calib = requireString(row, "calibrated_sensor_token", w);
    if (!sensor_to_ego.count(calib)) continue;
    if (key_frames_only && !optionalBool(row, "is_key_frame", w, false)) continue;
    sweeps.push_back(
        {requireTimestamp(row, w), requireString(row, "ego_pose_token", w), calib, requireString(row, "filename", w)});
  }
  if (sweeps.empty()) {
    throw InputError((dir / "sample_data.json").string() + ": no " + channel + " data for scene " + scene_name);
  }
  std::sort(sweeps.begin(), sweeps.end(), [](const Sweep& a, const Sweep& b) { return a.timestamp < b.timestamp; });

  std::unordered_set<std::string> needed_poses;
  for (const auto& s : sweeps) needed_poses.insert(s.ego_pose_token);
  std::unordered_map<std::string, Eigen::Isometry3d> ego_to_global;
  const auto ego_rows = readTable(dir, "ego_pose");
  for (size_t i = 0; i < ego_rows.size(); ++i) {
    const std::string w = rowWhere(dir, "ego_pose", i);
    const std::string token = requireString(ego_rows[i], "token", w);
    if (needed_poses.count(token)) ego_to_global.emplace(token, recordPose(ego_rows[i], w));
  }

  std::vector<FrameInfo> frames;
  frames.reserve(sweeps.size());
  for (const auto& s : sweeps) {
    const auto file = spec.path / s.filename;
    const auto ego = ego_to_global.find(s.ego_pose_token);
    if (ego == ego_to_global.end()) {
      throw InputError(file.string() + ": frame has no pose: ego_pose " + s.ego_pose_token + " is not in " +
                       (dir / "ego_pose.json").string());
    }
    frames.push_back({static_cast<double>(s.timestamp) * 1e-6, ego->second * sensor_to_ego.at(s.calib_token), file});
  }
  return Sequence(spec.name, std::move(frames), [](const FrameInfo& f) { return readNuscenesScan(f.file); });
}

}  // namespace lightloc::data
