// Checks of a model file's metadata made before anything is allocated: a CRC-valid file may still
// carry absurd sizes (head_blocks = 1,000,000 would allocate gigabytes) or keys this version does
// not know (a typo that would silently fall back to a default).
#pragma once

#include "lightloc/model/lightloc_model.h"
#include "ops/tensor_file.h"

#include <nlohmann/json.hpp>

#include <string>

namespace lightloc::model {

// The largest width or class count a model may declare, and the most regressor blocks: far above
// any trained model, far below what would exhaust memory.
constexpr uint64_t kMaxModelWidth = 1u << 16;
constexpr uint64_t kMaxModelClasses = 1u << 20;
constexpr uint64_t kMaxHeadBlocks = 64;

// InputError "<source>: config.<object>: unknown field ..." for a key ModelConfig::fromJson does not read.
void checkModelConfigKeys(const nlohmann::json& config, const std::string& source);

// InputError naming the field when an encoder width is beyond kMaxModelWidth or the kernels it
// implies exceed the elements the file stores under "encoder.".
void checkEncoderSizes(const EncoderConfig& config, const ops::TensorFile& file, const std::string& source);

// InputError naming the field when a size of `config` is zero or beyond the limits above, or when
// the weights it implies exceed those the file stores under the module's prefix.
void checkModelSizes(const ModelConfig& config, const ops::TensorFile& file, const std::string& source);

}  // namespace lightloc::model
