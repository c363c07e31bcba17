// Model metadata checks: known keys, size limits, and sizes against the stored tensors.
#include "lightloc/model/model_file_checks.h"

#include "base/error.h"

#include <initializer_list>

namespace lightloc::model {

void refuseUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed,
                       const std::string& where) {
  if (!object.is_object()) return;  // the readers report a missing or mistyped object themselves
  for (const auto& [key, value] : object.items()) {
    bool known = false;
    for (const char* name : allowed) known = known || key == name;
    if (known) continue;
    std::string list;
    for (const char* name : allowed) list += (list.empty() ? "" : ", ") + std::string(name);
    const std::string shown = nlohmann::json(key.substr(0, 40)).dump();  // escaped and cut
    throw InputError(where + ": unknown field " + shown + " (allowed: " + list + ")");
  }
}

namespace {

void onlyKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed, const std::string& where) {
  refuseUnknownKeys(object, allowed, where);
}

void checkRange(uint64_t value, uint64_t lo, uint64_t hi, const std::string& where) {
  if (value < lo || value > hi) {
    throw InputError(where + ": " + std::to_string(value) + " is outside [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]");
  }
}

// Elements of the tensors whose names start with `prefix` (what the file can fill).
uint64_t storedElements(const ops::TensorFile& file, const std::string& prefix) {
  uint64_t n = 0;
  for (const ops::NamedTensor& t : file.tensors) {
    if (t.name.rfind(prefix, 0) == 0) n += t.numel();
  }
  return n;
}

void checkStored(uint64_t needed, const ops::TensorFile& file, const std::string& prefix, const std::string& what,
                 const std::string& source) {
  const uint64_t stored = storedElements(file, prefix);
  if (needed > stored) {
    throw InputError(source + ": " + what + " needs at least " + std::to_string(needed) + " weights, but the file " +
                     "stores " + std::to_string(stored) + " under '" + prefix + "'");
  }
}

}  // namespace

void checkModelConfigKeys(const nlohmann::json& config, const std::string& source) {
  const std::string where = source + ": config";
  onlyKeys(config,
           {"encoder", "classifier", "regressor", "voxels", "pooling", "class_guidance", "coordinate_scale",
            "regressor_kind", "hierarchy"},
           where);
  if (!config.is_object()) return;
  if (config.contains("encoder")) onlyKeys(config["encoder"], {"conv_planes", "in_channels"}, where + ".encoder");
  if (config.contains("classifier")) {
    onlyKeys(config["classifier"], {"in_features", "hidden1", "hidden2", "classes", "dropout"}, where + ".classifier");
  }
  if (config.contains("regressor")) {
    onlyKeys(config["regressor"], {"channels", "hidden", "head_blocks"}, where + ".regressor");
  }
  if (config.contains("voxels")) onlyKeys(config["voxels"], {"voxel_size", "flip_z", "input"}, where + ".voxels");
  if (config.contains("hierarchy")) {
    onlyKeys(config["hierarchy"], {"in_features", "level1_classes", "classes", "hyper_hidden", "hidden"},
             where + ".hierarchy");
  }
}

void checkEncoderSizes(const EncoderConfig& config, const ops::TensorFile& file, const std::string& source) {
  for (size_t i = 0; i < config.conv_planes.size(); ++i) {
    checkRange(config.conv_planes[i], 1, kMaxModelWidth, source + ": encoder.conv_planes[" + std::to_string(i) + "]");
  }
  checkRange(config.in_channels, 1, kMaxModelWidth, source + ": encoder.in_channels");
  uint64_t weights = 0;  // within the limits: at most 9 x 27 x 2^32, no overflow
  for (const EncoderLayer& layer : encoderLayers(config)) {
    weights += uint64_t(layer.conv.volume()) * layer.conv.in_channels * layer.conv.out_channels;
  }
  checkStored(weights, file, "encoder.", "encoder", source);
}

void checkModelSizes(const ModelConfig& config, const ops::TensorFile& file, const std::string& source) {
  const std::string where = source + ": config";
  checkEncoderSizes(config.encoder, file, source);
  const ClassifierHeadConfig& cls = config.classifier;
  checkRange(cls.in_features, 1, kMaxModelWidth, where + ".classifier.in_features");
  checkRange(cls.hidden1, 1, kMaxModelWidth, where + ".classifier.hidden1");
  checkRange(cls.hidden2, 1, kMaxModelWidth, where + ".classifier.hidden2");
  checkRange(cls.classes, 1, kMaxModelClasses, where + ".classifier.classes");
  const RegressorHeadConfig& reg = config.regressor;
  checkRange(reg.channels, 1, kMaxModelWidth + kMaxModelClasses, where + ".regressor.channels");
  checkRange(reg.hidden, 1, 2 * (kMaxModelWidth + kMaxModelClasses), where + ".regressor.hidden");
  checkRange(reg.head_blocks, 0, kMaxHeadBlocks, where + ".regressor.head_blocks");
  if (config.hierarchy) {
    checkRange(config.hierarchy->classes, 1, kMaxModelClasses, where + ".hierarchy.classes");
    checkRange(config.hierarchy->hyper_hidden, 1, kMaxModelWidth, where + ".hierarchy.hyper_hidden");
    checkRange(config.hierarchy->hidden, 1, kMaxModelWidth, where + ".hierarchy.hidden");
  }
  // Within the limits the products fit in 64 bits; each module's weight matrices alone must be stored.
  checkStored(cls.in_features * cls.hidden1 + cls.hidden1 * cls.hidden2 + cls.hidden2 * cls.classes, file, "cls_heads.",
              "config.classifier", source);
  const uint64_t c = reg.channels, h = reg.hidden;
  checkStored((1 + reg.head_blocks) * (c * c + 2 * c * h) + c * c + c * h + h * 3, file, "reg_heads.",
              "config.regressor (head_blocks " + std::to_string(reg.head_blocks) + ")", source);
}

}  // namespace lightloc::model
