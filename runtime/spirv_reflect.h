// Minimal SPIR-V reflection: the descriptor bindings and push-constant block size a shader
// declares, so that every launcher's C++ view of its shader is checked when the pipeline is built.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>

#include <vulkan/vulkan.h>

namespace lightloc::rt {

struct ShaderInterface {
  std::map<uint32_t, VkDescriptorType> bindings;  // binding number (set 0) -> descriptor type
  uint32_t push_constant_bytes = 0;               // 0 when the shader has no push constants
};

// Reads the interface of a compute shader; throws Error on malformed or unsupported SPIR-V.
ShaderInterface reflectShader(const uint32_t* words, size_t count, const std::string& name);

}  // namespace lightloc::rt
