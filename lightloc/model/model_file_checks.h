// Checks of a model file's metadata made before anything is allocated: a CRC-valid file may still
// carry absurd sizes (head_blocks = 1,000,000 would allocate gigabytes) or keys this version does
// not know (a typo that would silently fall back to a default).
#pragma once

#include "base/error.h"
#include "lightloc/model/lightloc_model.h"
#include "ops/tensor/tensor_file.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <type_traits>

namespace lightloc::model {

// The largest width or class count a model may declare, and the most regressor blocks: far above
// any trained model, far below what would exhaust memory.
constexpr uint64_t kMaxModelWidth = 1u << 16;
constexpr uint64_t kMaxModelClasses = 1u << 20;
constexpr uint64_t kMaxHeadBlocks = 64;

// InputError "<where>: unknown field "<key>" (allowed: ...)" for a key of the JSON object `object`
// outside `allowed` (the key escaped and cut); nothing for a non-object (its reader reports it).
void refuseUnknownKeys(const nlohmann::json& object, std::initializer_list<const char*> allowed,
                       const std::string& where);

// The JSON integer `value` as T; InputError "<where>: must be a whole number from lo to hi" for a
// fraction, a non-number or a value beyond T. nlohmann's get<T>() would convert 1e30 to an integer,
// which is undefined behaviour, and wrap -1 to 2^64 - 1.
template <class T>
T jsonWholeNumber(const nlohmann::json& value, const std::string& where) {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>);
  constexpr auto lo = static_cast<int64_t>(std::numeric_limits<T>::min());
  constexpr auto hi = static_cast<uint64_t>(std::numeric_limits<T>::max());
  if (value.is_number_unsigned() && value.get<uint64_t>() <= hi) return static_cast<T>(value.get<uint64_t>());
  if (value.is_number_integer() && !value.is_number_unsigned()) {
    const int64_t v = value.get<int64_t>();
    if (v >= lo && (v < 0 || static_cast<uint64_t>(v) <= hi)) return static_cast<T>(v);
  }
  throw InputError(where + ": must be a whole number from " + std::to_string(lo) + " to " + std::to_string(hi));
}

// InputError "<source>: config.<object>: unknown field ..." for a key ModelConfig::fromJson does not read.
void checkModelConfigKeys(const nlohmann::json& config, const std::string& source);

// InputError naming the field when an encoder width is beyond kMaxModelWidth or the kernels it
// implies exceed the elements the file stores under "encoder.".
void checkEncoderSizes(const EncoderConfig& config, const ops::TensorFile& file, const std::string& source);

// InputError naming the field when a size of `config` is zero or beyond the limits above, or when
// the weights it implies exceed those the file stores under the module's prefix.
void checkModelSizes(const ModelConfig& config, const ops::TensorFile& file, const std::string& source);

}  // namespace lightloc::model
