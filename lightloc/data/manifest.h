// Dataset manifest: which sequences train and which test, the sensor and the voxel size.
// The JSON schema is documented in docs/data.md; the CLI and the trainers take a manifest file.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lightloc::data {

// One traversal to read: where it lives, which reader parses it and which frames to use.
struct SequenceSpec {
  std::string name;
  std::filesystem::path path;                         // absolute once read by readManifest
  std::string format;                                 // "kitti", "oxford", "qeoxford", "nclt", "nuscenes", "generic"
  std::optional<size_t> first_frame, last_frame;      // inclusive frame range; absent = from start / to end
  nlohmann::json options = nlohmann::json::object();  // reader-specific, e.g. {"pose_frame": "camera"}
};

// A whole dataset: training and test sequences plus the settings shared by all of them.
struct Manifest {
  std::string name;
  std::string sensor;
  double voxel_size = 0.25;
  std::vector<SequenceSpec> train, test;
  std::filesystem::path file;  // the manifest's own absolute path (empty until read or written)
};

// The format names openSequence() understands.
const std::vector<std::string>& knownFormats();

// Reads and validates a manifest; relative sequence paths resolve against the manifest's folder.
// Throws InputError naming the file and the field for a missing/mistyped/unknown field.
Manifest readManifest(const std::filesystem::path& file);

// Writes `m` atomically (tmp + rename); sequence paths are stored relative to the file's folder.
void writeManifest(const Manifest& m, const std::filesystem::path& file);

// Parses one sequence entry; `where` names the file and field for error messages (e.g. "a.json: train[0]").
SequenceSpec sequenceSpecFromJson(const nlohmann::json& j, const std::filesystem::path& base_dir,
                                  const std::string& where);

// The JSON form of one entry, with the path written relative to `base_dir` when possible.
nlohmann::json sequenceSpecToJson(const SequenceSpec& spec, const std::filesystem::path& base_dir);

}  // namespace lightloc::data
