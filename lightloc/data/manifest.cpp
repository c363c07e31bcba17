// Manifest JSON <-> Manifest, with paths resolved against (and written relative to) the file's folder.
#include "lightloc/data/manifest.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "lightloc/data/json_fields.h"
#include "lightloc/data/text_lines.h"

#include <algorithm>
#include <cmath>

namespace lightloc::data {

namespace {

std::filesystem::path folderOf(const std::filesystem::path& file) {
  return std::filesystem::absolute(file).lexically_normal().parent_path();
}

std::vector<SequenceSpec> readSequenceList(const nlohmann::json& root, const char* key,
                                           const std::filesystem::path& base_dir, const std::string& file) {
  if (!root.contains(key)) throw InputError(file + ": " + key + ": missing required field (use [] for none)");
  const auto& list = root.at(key);
  if (!list.is_array()) throw InputError(file + ": " + key + ": must be an array of sequences");
  std::vector<SequenceSpec> specs;
  for (size_t i = 0; i < list.size(); ++i) {
    specs.push_back(sequenceSpecFromJson(list[i], base_dir, file + ": " + key + "[" + std::to_string(i) + "]"));
    // Outputs are named after the sequences: a repeated name is found here, not after the first is written.
    for (size_t k = 0; k < i; ++k) {
      if (specs[k].name == specs[i].name) {
        throw InputError(file + ": " + key + "[" + std::to_string(i) + "].name: \"" + specs[i].name +
                         "\" is also the name of " + key + "[" + std::to_string(k) + "]; names must be unique");
      }
    }
  }
  return specs;
}

}  // namespace

const std::vector<std::string>& knownFormats() {
  static const std::vector<std::string> formats = {"kitti", "oxford", "qeoxford", "nclt", "nuscenes", "generic"};
  return formats;
}

SequenceSpec sequenceSpecFromJson(const nlohmann::json& j, const std::filesystem::path& base_dir,
                                  const std::string& where) {
  checkKnownKeys(j, {"name", "path", "format", "first_frame", "last_frame", "options"}, where);
  SequenceSpec spec;
  spec.name = requireString(j, "name", where);
  if (spec.name.empty()) throw InputError(where + ".name: must not be empty");
  const std::string path = requireString(j, "path", where);
  if (path.empty()) throw InputError(where + ".path: must not be empty");
  spec.path = (base_dir / path).lexically_normal();
  spec.format = requireString(j, "format", where);
  const auto& formats = knownFormats();
  if (std::find(formats.begin(), formats.end(), spec.format) == formats.end()) {
    std::string list;
    for (const auto& f : formats) list += (list.empty() ? "" : ", ") + f;
    throw InputError(where + ".format: unknown format " + quoteForMessage(spec.format) + " (known: " + list + ")");
  }
  spec.first_frame = optionalIndex(j, "first_frame", where);
  spec.last_frame = optionalIndex(j, "last_frame", where);
  if (spec.first_frame && spec.last_frame && *spec.first_frame > *spec.last_frame) {
    throw InputError(where + ": first_frame " + std::to_string(*spec.first_frame) + " is after last_frame " +
                     std::to_string(*spec.last_frame));
  }
  if (j.contains("options")) {
    if (!j.at("options").is_object()) throw InputError(where + ".options: must be a JSON object");
    spec.options = j.at("options");
  }
  return spec;
}

nlohmann::json sequenceSpecToJson(const SequenceSpec& spec, const std::filesystem::path& base_dir) {
  const auto absolute = std::filesystem::absolute(spec.path).lexically_normal();
  auto relative = absolute.lexically_relative(base_dir);
  nlohmann::json j;
  j["name"] = spec.name;
  // A path on another root has no relative form; the absolute one is still correct.
  j["path"] = relative.empty() ? absolute.generic_string() : relative.generic_string();
  j["format"] = spec.format;
  if (spec.first_frame) j["first_frame"] = *spec.first_frame;
  if (spec.last_frame) j["last_frame"] = *spec.last_frame;
  j["options"] = spec.options.is_null() ? nlohmann::json::object() : spec.options;
  return j;
}

Manifest readManifest(const std::filesystem::path& file) {
  const std::string name = file.string();
  const nlohmann::json root = readJsonFile(file);
  checkKnownKeys(root, {"name", "sensor", "voxel_size", "train", "test"}, name);
  Manifest m;
  m.file = std::filesystem::absolute(file).lexically_normal();
  m.name = requireString(root, "name", name);
  m.sensor = requireString(root, "sensor", name);
  m.voxel_size = requireNumber(root, "voxel_size", name);
  if (!(m.voxel_size > 0.0)) throw InputError(name + ".voxel_size: must be positive");
  const auto base_dir = folderOf(file);
  m.train = readSequenceList(root, "train", base_dir, name);
  m.test = readSequenceList(root, "test", base_dir, name);
  if (m.train.empty() && m.test.empty()) throw InputError(name + ": train and test are both empty");
  return m;
}

void writeManifest(const Manifest& m, const std::filesystem::path& file) {
  if (m.name.empty()) throw InputError(file.string() + ": manifest name must not be empty");
  if (!(m.voxel_size > 0.0) || !std::isfinite(m.voxel_size)) {
    throw InputError(file.string() + ": voxel_size must be a positive finite number");
  }
  const auto base_dir = folderOf(file);
  nlohmann::json root;
  root["name"] = m.name;
  root["sensor"] = m.sensor;
  root["voxel_size"] = m.voxel_size;
  root["train"] = nlohmann::json::array();
  root["test"] = nlohmann::json::array();
  for (const auto& spec : m.train) root["train"].push_back(sequenceSpecToJson(spec, base_dir));
  for (const auto& spec : m.test) root["test"].push_back(sequenceSpecToJson(spec, base_dir));
  // Normalised so that "out/../m.json" works even when "out" does not exist.
  writeFileAtomically(std::filesystem::absolute(file).lexically_normal(), root.dump(2) + "\n");
}

}  // namespace lightloc::data
