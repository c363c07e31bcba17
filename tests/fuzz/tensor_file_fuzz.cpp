// Fuzz target: the tensor file (ops/tensor/tensor_file) and the model/encoder checks that run on it before
// anything is allocated on a device: readEncoderInfo (kind, config, sizes against the stored
// tensors) and, for scene-memory models, SceneMemory::read. No Vulkan device is needed.
// The input's last 4 bytes are replaced by the CRC-32 of the others, or almost every mutation
// would stop at the checksum and the parser behind it would never be reached.
#include "lightloc/model/lightloc_model.h"
#include "lightloc/model/model_file_checks.h"
#include "lightloc/model/scene_memory.h"
#include "ops/tensor/tensor_file.h"
#include "tests/fuzz/fuzz_support.h"

#include <zlib.h>

#include <cstring>
#include <vector>

namespace {

namespace m = lightloc::model;
using lightloc::fuzz::fail;

// Every tensor's data must be exactly its shape's elements, the product taken without wrapping.
void checkTensors(const lightloc::ops::TensorFile& file) {
  for (const auto& t : file.tensors) {
    uint64_t numel = 1;
    for (uint64_t d : t.shape) {
      if (__builtin_mul_overflow(numel, d, &numel)) fail("tensor '" + t.name + "': its shape's product wraps");
    }
    if (numel > t.data.size() / 4 || t.data.size() != numel * 4) fail("tensor '" + t.name + "': data size");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<uint8_t> bytes(data, data + size);
  if (bytes.size() >= 4) {
    const uint32_t crc = static_cast<uint32_t>(crc32(0L, bytes.data(), static_cast<uInt>(bytes.size() - 4)));
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  const auto path = lightloc::fuzz::writeScratchFile("model.llt", bytes.data(), bytes.size());
  lightloc::fuzz::expectInputError([&] {
    const lightloc::ops::TensorFile file = lightloc::ops::readTensorFile(path);
    checkTensors(file);
    const m::EncoderFileInfo info = m::readEncoderInfo(path);
    const nlohmann::json& meta = file.metadata;
    if (meta.value("kind", "") != "lightloc-model") return;
    const std::string source = path.string();
    m::checkModelConfigKeys(meta.at("config"), source);
    const m::ModelConfig config = m::ModelConfig::fromJson(meta.at("config"), source);
    m::checkModelSizes(config, file, source);
    if (config.regressor_kind == m::RegressorKind::kMemory) {
      const m::SceneMemory memory = m::SceneMemory::read(file, source, config.encoder.conv_planes[8],
                                                         static_cast<uint32_t>(config.classifier.classes));
      if (memory.classes() != config.classifier.classes) fail("SceneMemory::read: class count");
    }
  });
  return 0;
}
