// Minimal SPIR-V reflection: the descriptor bindings and push-constant block size a shader
// declares, so that every launcher's C++ view of its shader is checked when the pipeline is built.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

namespace lightloc::rt {

struct ShaderInterface {
  std::map<uint32_t, VkDescriptorType> bindings;  // binding number (set 0) -> descriptor type
  uint32_t push_constant_bytes = 0;               // 0 when the shader has no push constants
  std::vector<uint32_t> capabilities;             // operands of every OpCapability
  uint32_t subgroup_operations = 0;               // VkSubgroupFeatureFlags the capabilities need
  uint32_t local_size[3] = {1, 1, 1};             // workgroup size with default spec constants
  int32_t local_size_spec_id[3] = {-1, -1, -1};   // constant_id setting each dimension, -1 = fixed
};

// SPIR-V capability numbers LightLoc-VK maps to device features.
enum SpirvCapability : uint32_t {
  kCapFloat16 = 9,
  kCapFloat64 = 10,
  kCapInt64 = 11,
  kCapInt64Atomics = 12,
  kCapInt16 = 22,
  kCapGroupNonUniform = 61,
  kCapStorageBuffer16BitAccess = 4433,
};

// The workgroup size in dimension `dim` once `spec_constants` (values of constant_id 0, 1, ...)
// are applied.
uint32_t workgroupSize(const ShaderInterface& iface, int dim, const std::vector<uint32_t>& spec_constants);

// Reads the interface of a compute shader; throws Error on malformed or unsupported SPIR-V.
ShaderInterface reflectShader(const uint32_t* words, size_t count, const std::string& name);

}  // namespace lightloc::rt
