// What LightLoc-VK needs from a Vulkan device, read from the embedded shaders' SPIR-V (capabilities:
// subgroup operation classes, 64-bit integers and atomics, 16-bit storage) plus full subgroups of a
// chosen size (every subgroup shader assumes a workgroup is whole subgroups). Checked at device
// choice (Context::create, `lightloc devices`) and at Context::adopt against what the host enabled.
#pragma once

#include "runtime/device_info.h"

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::rt {

struct DeviceRequirements {
  uint32_t subgroup_operations = 0;   // VkSubgroupFeatureFlags: union over every shader
  bool shader_int64 = false;          // some shader declares the Int64 capability
  bool buffer_int64_atomics = false;  // Int64Atomics (the sparse hash table)
  bool storage_16bit = false;         // StorageBuffer16BitAccess
  bool shader_float16 = false;        // Float16
  bool full_subgroups = false;        // subgroup size control + computeFullSubgroups (any subgroup shader)
};

// The requirements of every embedded shader (reflected once per process).
const DeviceRequirements& shaderRequirements();

// Each requirement `device` fails, as a short phrase ("64-bit buffer atomics
// (shaderBufferInt64Atomics)"); empty when the device can run LightLoc-VK.
std::vector<std::string> missingRequirements(const DeviceDescription& device,
                                             const DeviceRequirements& needs = shaderRequirements());

// The names of the subgroup operation classes in `flags` ("basic, vote, shuffle").
std::string subgroupOperationNames(uint32_t flags);

// Joins phrases with "; " for an error message.
std::string joinReasons(const std::vector<std::string>& reasons);

// True when the device's usable API version (or an offered extension) provides subgroup size
// control structures (Vulkan 1.3 or VK_EXT_subgroup_size_control).
bool hasSubgroupSizeControlApi(const DeviceDescription& device);
// True when shaderBufferInt64Atomics can be queried and enabled (Vulkan 1.2 or VK_KHR_shader_atomic_int64).
bool hasAtomicInt64Api(const DeviceDescription& device);

}  // namespace lightloc::rt
