// The LightLoc model container: configuration, one-file save/load, and the inference heads.
#include "lightloc/model/lightloc_model.h"

#include "base/error.h"
#include "lightloc/model/model_file_checks.h"
#include "ops/concat.h"
#include "ops/elementwise.h"
#include "ops/gather.h"
#include "ops/l2norm.h"
#include "ops/tensor/tensor_file.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace lightloc::model {

namespace {

constexpr int kFormatVersion = 1;

template <class T>
T field(const nlohmann::json& j, const char* key, const std::string& source) {
  if (!j.is_object() || !j.contains(key)) throw InputError(source + ": missing field '" + key + "'");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    return jsonWholeNumber<T>(j.at(key), source + ": field '" + key + "'");  // get<T>() of 1e30 is UB
  }
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw InputError(source + ": field '" + key + "' has the wrong type");
  }
}

// Reads metadata field `key`: `count` centres of 3 finite numbers each.
std::vector<Eigen::Vector3d> readCentres(const nlohmann::json& meta, const char* key, uint64_t count,
                                         const std::string& source) {
  const auto values = field<std::vector<std::vector<double>>>(meta, key, source);
  if (values.size() != count) {
    throw InputError(source + ": field '" + key + "' has " + std::to_string(values.size()) + " entries, expected " +
                     std::to_string(count));
  }
  std::vector<Eigen::Vector3d> out(count);
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i].size() != 3 ||
        !std::all_of(values[i].begin(), values[i].end(), [](double v) { return std::isfinite(v); })) {
      throw InputError(source + ": " + key + "[" + std::to_string(i) + "] must hold 3 finite numbers");
    }
    out[i] = Eigen::Vector3d(values[i][0], values[i][1], values[i][2]);
  }
  return out;
}

// The "voxels" object of model and encoder files; "input" is absent in files written before it
// existed (they all fed xyz).
nlohmann::json voxelsJson(const VoxelConfig& voxels) {
  return {{"voxel_size", voxels.voxel_size}, {"flip_z", voxels.flip_z}, {"input", encoderInputName(voxels.input)}};
}

VoxelConfig voxelsFromJson(const nlohmann::json& vox, const std::string& source) {
  VoxelConfig voxels;
  voxels.voxel_size = field<float>(vox, "voxel_size", source + " voxels");
  voxels.flip_z = field<bool>(vox, "flip_z", source + " voxels");
  if (vox.contains("input")) {
    voxels.input = parseEncoderInput(field<std::string>(vox, "input", source + " voxels"), source + " voxels.input");
  }
  return voxels;
}

const char* poolingName(ops::sparse::GlobalPoolMode mode) {
  return mode == ops::sparse::GlobalPoolMode::Max ? "max" : "average";
}

}  // namespace

nlohmann::json encoderConfigToJson(const EncoderConfig& config) {
  return {{"conv_planes", config.conv_planes}, {"in_channels", config.in_channels}};
}

EncoderConfig encoderConfigFromJson(const nlohmann::json& j, const std::string& source) {
  EncoderConfig config;
  const auto planes = field<nlohmann::json>(j, "conv_planes", source + " encoder");
  if (!planes.is_array() || planes.size() != config.conv_planes.size()) {
    throw InputError(source + ": encoder.conv_planes must be an array of " + std::to_string(config.conv_planes.size()) +
                     " widths");
  }
  for (size_t i = 0; i < planes.size(); ++i) {
    config.conv_planes[i] =
        jsonWholeNumber<uint32_t>(planes[i], source + ": encoder.conv_planes[" + std::to_string(i) + "]");
  }
  config.in_channels = field<uint32_t>(j, "in_channels", source + " encoder");
  encoderLayers(config);  // validates the widths
  return config;
}

ModelConfig ModelConfig::released(const EncoderConfig& encoder, uint64_t classes) {
  ModelConfig config;
  config.encoder = encoder;
  config.classifier.in_features = encoder.conv_planes[8];
  config.classifier.classes = classes;
  config.regressor = RegressorHeadConfig::fromClasses(classes, encoder.conv_planes[8]);
  return config;
}

void ModelConfig::validate(const std::string& what) const {
  const uint64_t c = encoder.conv_planes[8];
  if (classifier.in_features != c) {
    throw InputError(what + ": classifier input " + std::to_string(classifier.in_features) + " != encoder output " +
                     std::to_string(c));
  }
  if (regressor.channels != c + classifier.classes) {
    throw InputError(what + ": regressor channels " + std::to_string(regressor.channels) + " != classes + encoder " +
                     std::to_string(c + classifier.classes));
  }
  if (!(coordinate_scale > 0.0f) || !std::isfinite(coordinate_scale)) {
    throw InputError(what + ": coordinate_scale must be a positive number");
  }
  if (hierarchy && (hierarchy->in_features != c || hierarchy->level1_classes != classifier.classes)) {
    throw InputError(what + ": hierarchy in_features / level1_classes " + std::to_string(hierarchy->in_features) +
                     " / " + std::to_string(hierarchy->level1_classes) + " != encoder output / classes " +
                     std::to_string(c) + " / " + std::to_string(classifier.classes));
  }
  if (!(voxels.voxel_size > 0.0f) || !std::isfinite(voxels.voxel_size)) {
    throw InputError(what + ": voxel_size must be a positive number");
  }
}

nlohmann::json ModelConfig::toJson() const {
  nlohmann::json j = {
      {"encoder", encoderConfigToJson(encoder)},
      {"classifier",
       {{"in_features", classifier.in_features},
        {"hidden1", classifier.hidden1},
        {"hidden2", classifier.hidden2},
        {"classes", classifier.classes},
        {"dropout", classifier.dropout}}},
      {"regressor",
       {{"channels", regressor.channels}, {"hidden", regressor.hidden}, {"head_blocks", regressor.head_blocks}}},
      {"voxels", voxelsJson(voxels)},
      {"pooling", poolingName(pooling)},
      {"class_guidance", class_guidance},
      {"coordinate_scale", coordinate_scale},
      {"regressor_kind", regressor_kind == RegressorKind::kMemory ? "memory" : "mlp"}};
  if (hierarchy) {
    j["hierarchy"] = {{"in_features", hierarchy->in_features},
                      {"level1_classes", hierarchy->level1_classes},
                      {"classes", hierarchy->classes},
                      {"hyper_hidden", hierarchy->hyper_hidden},
                      {"hidden", hierarchy->hidden}};
  }
  return j;
}

ModelConfig ModelConfig::fromJson(const nlohmann::json& j, const std::string& source) {
  ModelConfig c;
  c.encoder = encoderConfigFromJson(field<nlohmann::json>(j, "encoder", source), source);
  const auto cls = field<nlohmann::json>(j, "classifier", source);
  const std::string cs = source + " classifier";
  c.classifier.in_features = field<uint64_t>(cls, "in_features", cs);
  c.classifier.hidden1 = field<uint64_t>(cls, "hidden1", cs);
  c.classifier.hidden2 = field<uint64_t>(cls, "hidden2", cs);
  c.classifier.classes = field<uint64_t>(cls, "classes", cs);
  c.classifier.dropout = field<float>(cls, "dropout", cs);
  const auto reg = field<nlohmann::json>(j, "regressor", source);
  const std::string rs = source + " regressor";
  c.regressor.channels = field<uint64_t>(reg, "channels", rs);
  c.regressor.hidden = field<uint64_t>(reg, "hidden", rs);
  c.regressor.head_blocks = field<uint64_t>(reg, "head_blocks", rs);
  const auto vox = field<nlohmann::json>(j, "voxels", source);
  c.voxels = voxelsFromJson(vox, source);
  const auto pooling = field<std::string>(j, "pooling", source);
  if (pooling == "average") {
    c.pooling = ops::sparse::GlobalPoolMode::Average;
  } else if (pooling == "max") {
    c.pooling = ops::sparse::GlobalPoolMode::Max;
  } else {
    throw InputError(source + ": pooling must be 'average' or 'max', not '" + pooling + "'");
  }
  c.class_guidance = j.contains("class_guidance") ? field<bool>(j, "class_guidance", source) : true;
  c.coordinate_scale = j.contains("coordinate_scale") ? field<float>(j, "coordinate_scale", source) : 1.0f;
  if (j.contains("regressor_kind")) {
    const auto kind = field<std::string>(j, "regressor_kind", source);
    if (kind != "mlp" && kind != "memory") {
      throw InputError(source + ": regressor_kind must be 'mlp' or 'memory', not '" + kind + "'");
    }
    c.regressor_kind = kind == "memory" ? RegressorKind::kMemory : RegressorKind::kMlp;
  }
  if (j.contains("hierarchy")) {
    const auto h = field<nlohmann::json>(j, "hierarchy", source);
    const std::string hs = source + " hierarchy";
    HierarchicalHeadConfig hc;
    hc.in_features = field<uint64_t>(h, "in_features", hs);
    hc.level1_classes = field<uint64_t>(h, "level1_classes", hs);
    hc.classes = field<uint64_t>(h, "classes", hs);
    hc.hyper_hidden = field<uint64_t>(h, "hyper_hidden", hs);
    hc.hidden = field<uint64_t>(h, "hidden", hs);
    if (!hc.classes || !hc.hyper_hidden || !hc.hidden) throw InputError(hs + ": classes and widths must be positive");
    c.hierarchy = hc;
  }
  c.validate(source);
  return c;
}

LightLocModel::LightLocModel(rt::Context& context, const ModelConfig& config) : context_(context), config_(config) {
  config_.validate("model config");
  encoder_ = std::make_unique<Encoder>(context, config_.encoder);
  classifier_ = std::make_unique<ClassifierHead>(context, config_.classifier);
  regressor_ = std::make_unique<RegressorHead>(context, config_.regressor);
  centres.assign(config_.classifier.classes, Eigen::Vector3d::Zero());
  if (config_.hierarchy) {
    fine_classifier_ = std::make_unique<HierarchicalHead>(context, *config_.hierarchy);
    fine_centres.assign(config_.classifier.classes * config_.hierarchy->classes, Eigen::Vector3d::Zero());
  }
}

HierarchicalHead& LightLocModel::fineClassifier() {
  if (!fine_classifier_) throw Error("model: not hierarchical (no level-2 classifier)");
  return *fine_classifier_;
}

void LightLocModel::save(const std::filesystem::path& path, const nlohmann::json& extra) {
  ops::TensorFile file;
  nlohmann::json centres_json = nlohmann::json::array();
  for (const Eigen::Vector3d& c : centres) centres_json.push_back({c.x(), c.y(), c.z()});
  file.metadata = {{"kind", "lightloc-model"},
                   {"version", kFormatVersion},
                   {"config", config_.toJson()},
                   {"mean", {mean.x(), mean.y(), mean.z()}},
                   {"centres", centres_json}};
  if (extra.is_object()) file.metadata["training"] = extra;
  if (config_.regressor_kind == RegressorKind::kMemory) {
    if (memory.rows() == 0) throw Error("model: a memory-regressor model cannot be saved with an empty memory");
    memory.appendTo(file);
  }
  map.appendTo(file);
  ops::appendModuleTensors(file, *encoder_, "encoder.");
  ops::appendModuleTensors(file, *classifier_, "cls_heads.");
  ops::appendModuleTensors(file, *regressor_, "reg_heads.");
  if (fine_classifier_) {
    nlohmann::json fine = nlohmann::json::array();
    for (const Eigen::Vector3d& c : fine_centres) fine.push_back({c.x(), c.y(), c.z()});
    file.metadata["fine_centres"] = fine;
    ops::appendModuleTensors(file, *fine_classifier_, "cls2_heads.");
  }
  ops::writeTensorFile(path, file);
}

std::unique_ptr<LightLocModel> LightLocModel::load(rt::Context& context, const std::filesystem::path& path) {
  const ops::TensorFile file = ops::readTensorFile(path);
  const std::string source = path.string();
  const nlohmann::json& meta = file.metadata;
  const auto kind = field<std::string>(meta, "kind", source);
  if (kind != "lightloc-model") {
    throw InputError(source + ": is a '" + kind + "' file, not a model (train one with `lightloc train`)");
  }
  const int version = field<int>(meta, "version", source);
  if (version != kFormatVersion) {
    throw InputError(source + ": model format version " + std::to_string(version) + " is not supported (expected " +
                     std::to_string(kFormatVersion) + ")");
  }
  const nlohmann::json config_json = field<nlohmann::json>(meta, "config", source);
  checkModelConfigKeys(config_json, source);
  const ModelConfig config = ModelConfig::fromJson(config_json, source);
  checkModelSizes(config, file, source);  // before the model allocates what the metadata asks for
  auto model = std::make_unique<LightLocModel>(context, config);
  const auto mean = field<std::vector<double>>(meta, "mean", source);
  if (mean.size() != 3 || !std::all_of(mean.begin(), mean.end(), [](double v) { return std::isfinite(v); })) {
    throw InputError(source + ": field 'mean' must hold 3 finite numbers");
  }
  model->mean = Eigen::Vector3d(mean[0], mean[1], mean[2]);
  model->centres = readCentres(meta, "centres", model->classes(), source);
  ops::loadModuleTensors(file, *model->encoder_, "encoder.", source);
  ops::loadModuleTensors(file, *model->classifier_, "cls_heads.", source);
  ops::loadModuleTensors(file, *model->regressor_, "reg_heads.", source);
  if (model->config_.regressor_kind == RegressorKind::kMemory) {
    model->memory =
        SceneMemory::read(file, source, model->encoder_->outChannels(), static_cast<uint32_t>(model->classes()));
  }
  model->map = SceneMap::read(file, source);
  if (model->fine_classifier_) {
    model->fine_centres = readCentres(meta, "fine_centres", model->fine_centres.size(), source);
    ops::loadModuleTensors(file, *model->fine_classifier_, "cls2_heads.", source);
  }
  return model;
}

void saveEncoder(const std::filesystem::path& path, Encoder& encoder, const VoxelConfig& voxels,
                 const nlohmann::json& extra) {
  ops::TensorFile file;
  file.metadata = {{"kind", "lightloc-encoder"},
                   {"version", kFormatVersion},
                   {"encoder", encoderConfigToJson(encoder.config())},
                   {"voxels", voxelsJson(voxels)}};
  if (extra.is_object()) file.metadata["training"] = extra;
  ops::appendModuleTensors(file, encoder, "encoder.");
  ops::writeTensorFile(path, file);
}

EncoderFileInfo readEncoderInfo(const std::filesystem::path& path) {
  const ops::TensorFile file = ops::readTensorFile(path);
  const std::string source = path.string();
  EncoderFileInfo info;
  info.metadata = file.metadata;
  const auto kind = field<std::string>(file.metadata, "kind", source);
  if (kind == "lightloc-encoder") {
    info.config = encoderConfigFromJson(field<nlohmann::json>(file.metadata, "encoder", source), source);
    checkEncoderSizes(info.config, file, source);  // the trainer allocates what it says
    const auto vox = field<nlohmann::json>(file.metadata, "voxels", source);
    info.voxels = voxelsFromJson(vox, source);
  } else if (kind == "lightloc-model") {
    const nlohmann::json config_json = field<nlohmann::json>(file.metadata, "config", source);
    checkModelConfigKeys(config_json, source);
    const ModelConfig c = ModelConfig::fromJson(config_json, source);
    checkModelSizes(c, file, source);
    info.config = c.encoder;
    info.voxels = c.voxels;
  } else {
    throw InputError(source + ": is a '" + kind + "' file, not an encoder or a model");
  }
  return info;
}

void loadEncoderWeights(const std::filesystem::path& path, Encoder& encoder) {
  const ops::TensorFile file = ops::readTensorFile(path);
  ops::loadModuleTensors(file, encoder, "encoder.", path.string());
}

void regressorInput(rt::Stream& stream, const ops::Tensor& class_feature, const ops::GatherIndex& row_frames,
                    const ops::Tensor& descriptors, ops::Tensor& gathered_class, ops::Tensor& out) {
  ops::gatherRows(stream, class_feature, row_frames, gathered_class);
  ops::concatColumns(stream, gathered_class, descriptors, out);
}

Prediction predict(rt::Stream& stream, LightLocModel& model, const EncodedBatch& batch) {
  rt::Context& context = model.encoder().kernelOf(0).value.context();
  Prediction p;
  p.pooled = ops::sparse::globalPool(stream, batch.descriptors, model.config().pooling);
  p.logits = model.classifier().forward(stream, p.pooled, {false, nullptr});
  const uint64_t frames = batch.frame_offsets.size() - 1;
  p.class_feature = ops::Tensor(context, "predict.class_feature", frames, model.classes());
  if (model.config().class_guidance) {
    ops::l2NormalizeForward(stream, p.logits, p.class_feature);
  }  // else: zero class channels (tensors start zeroed)
  std::vector<int32_t> row_frame(batch.descriptors.rows());
  for (uint64_t f = 0; f < frames; ++f)
    for (uint64_t r = batch.frame_offsets[f]; r < batch.frame_offsets[f + 1]; ++r)
      row_frame[r] = static_cast<int32_t>(f);
  const ops::GatherIndex index = ops::GatherIndex::build(context, "predict.row_frames", row_frame, frames);
  ops::Tensor gathered(context, "predict.row_class", row_frame.size(), model.classes());
  ops::Tensor input(context, "predict.regressor_input", row_frame.size(), model.config().regressor.channels);
  regressorInput(stream, p.class_feature, index, batch.descriptors.features, gathered, input);
  if (model.config().regressor_kind == RegressorKind::kMemory) {
    // The memory's coordinates need the searched classes: localize::MemoryPoseSearch fills them.
    p.coordinates = ops::Tensor(context, "predict.coordinates", row_frame.size(), 3);
  } else {
    const ops::Tensor& scaled = model.regressor().forward(stream, input, {false, nullptr});
    p.coordinates = ops::Tensor(context, "predict.coordinates", scaled.rows(), 3);
    ops::scale(stream, scaled, model.config().coordinate_scale, p.coordinates);
  }
  return p;
}

const ops::Tensor& predictFine(rt::Stream& stream, LightLocModel& model, const ops::Tensor& pooled,
                               const std::vector<float>& level1_probabilities) {
  HierarchicalHead& head = model.fineClassifier();
  rt::Context& context = stream.context();
  const ops::Tensor probabilities = ops::Tensor::fromHost(context, "predict.level1_probabilities", pooled.rows(),
                                                          model.classes(), level1_probabilities);
  ops::Tensor input(context, "predict.fine_input", pooled.rows(), head.inputWidth());
  ops::concatColumns(stream, probabilities, pooled, input);
  return head.forward(stream, input, {false, nullptr});
}

std::vector<float> memoryCoordinates(const LightLocModel& model, const std::vector<float>& descriptors,
                                     uint32_t predicted_class) {
  const uint64_t channels = model.memory.channels();
  return model.memory.lookup(descriptors, channels ? descriptors.size() / channels : 0, predicted_class);
}

std::vector<std::pair<uint32_t, double>> classConfidence(const std::vector<float>& logits, uint64_t frames,
                                                         uint64_t classes) {
  const std::vector<float> probabilities = softmaxRows(logits, frames, classes);
  std::vector<std::pair<uint32_t, double>> out;
  for (uint64_t f = 0; f < frames; ++f) {
    const float* row = probabilities.data() + f * classes;
    const uint64_t best = static_cast<uint64_t>(std::max_element(row, row + classes) - row);
    out.emplace_back(static_cast<uint32_t>(best), double(row[best]));
  }
  return out;
}

}  // namespace lightloc::model
