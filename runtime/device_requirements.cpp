// LightLoc-VK's device requirements: reflected from the embedded SPIR-V, checked against a device.
#include "runtime/device_requirements.h"

#include "runtime/shader_registry.h"
#include "runtime/spirv_reflect.h"

#include <algorithm>

namespace lightloc::rt {

const DeviceRequirements& shaderRequirements() {
  static const DeviceRequirements needs = [] {
    DeviceRequirements r;
    for (const EmbeddedShader& s : embeddedShaders()) {
      const ShaderInterface iface = reflectShader(s.code, s.words, s.name);
      r.subgroup_operations |= iface.subgroup_operations;
      for (uint32_t cap : iface.capabilities) {
        if (cap == kCapInt64) r.shader_int64 = true;
        if (cap == kCapInt64Atomics) r.buffer_int64_atomics = true;
        if (cap == kCapStorageBuffer16BitAccess) r.storage_16bit = true;
        if (cap == kCapFloat16) r.shader_float16 = true;
      }
    }
    r.full_subgroups = r.subgroup_operations != 0;
    return r;
  }();
  return needs;
}

std::string subgroupOperationNames(uint32_t flags) {
  static const std::pair<uint32_t, const char*> names[] = {
      {VK_SUBGROUP_FEATURE_BASIC_BIT, "basic"},
      {VK_SUBGROUP_FEATURE_VOTE_BIT, "vote"},
      {VK_SUBGROUP_FEATURE_ARITHMETIC_BIT, "arithmetic"},
      {VK_SUBGROUP_FEATURE_BALLOT_BIT, "ballot"},
      {VK_SUBGROUP_FEATURE_SHUFFLE_BIT, "shuffle"},
      {VK_SUBGROUP_FEATURE_SHUFFLE_RELATIVE_BIT, "shuffle_relative"},
      {VK_SUBGROUP_FEATURE_CLUSTERED_BIT, "clustered"},
      {VK_SUBGROUP_FEATURE_QUAD_BIT, "quad"}};
  std::string out;
  for (const auto& [bit, name] : names) {
    if (flags & bit) out += (out.empty() ? "" : ", ") + std::string(name);
  }
  return out.empty() ? "none" : out;
}

std::string joinReasons(const std::vector<std::string>& reasons) {
  std::string out;
  for (const auto& r : reasons) out += (out.empty() ? "" : "; ") + r;
  return out;
}

bool hasSubgroupSizeControlApi(const DeviceDescription& d) {
  return d.vk_api_version >= VK_API_VERSION_1_3 || d.has_ext_subgroup_size_control;
}

bool hasAtomicInt64Api(const DeviceDescription& d) {
  return d.vk_api_version >= VK_API_VERSION_1_2 || d.has_ext_atomic_int64;
}

std::vector<std::string> missingRequirements(const DeviceDescription& d, const DeviceRequirements& needs) {
  std::vector<std::string> out;
  const DeviceFeatures& f = d.features;
  if (d.vk_api_version < VK_API_VERSION_1_1) out.push_back("Vulkan 1.1 (the device offers " + d.api_version + ")");
  if (needs.subgroup_operations) {
    if (!f.subgroup_in_compute) {
      out.push_back("subgroup operations in compute shaders (supportedStages lacks COMPUTE)");
    } else if (const uint32_t lacking = needs.subgroup_operations & ~f.subgroup_operations) {
      out.push_back("subgroup operations " + subgroupOperationNames(lacking) +
                    " in compute shaders (supportedOperations)");
    }
  }
  if (needs.shader_int64 && !f.shader_int64) out.push_back("64-bit integers in shaders (shaderInt64)");
  if (needs.buffer_int64_atomics && !f.buffer_int64_atomics) {
    out.push_back(
        "64-bit buffer atomics (shaderBufferInt64Atomics; Vulkan 1.2 or VK_KHR_shader_atomic_int64), for the sparse "
        "hash table");
  }
  if (needs.storage_16bit && !f.storage_16bit) out.push_back("16-bit storage buffers (storageBuffer16BitAccess)");
  if (needs.shader_float16 && !f.shader_float16) out.push_back("16-bit floats in shaders (shaderFloat16)");
  if (needs.full_subgroups) {
    if (!f.subgroup_size_control || !hasSubgroupSizeControlApi(d)) {
      out.push_back("subgroup size control (subgroupSizeControl; Vulkan 1.3 or VK_EXT_subgroup_size_control)");
    } else {
      if (!f.compute_full_subgroups) out.push_back("full compute subgroups (computeFullSubgroups)");
      if (!f.size_control_in_compute)
        out.push_back("a required subgroup size in compute shaders (requiredSubgroupSizeStages lacks COMPUTE)");
      const uint32_t sg = d.limits.subgroup_size;
      if (f.size_control_in_compute && (sg < f.min_subgroup_size || sg > f.max_subgroup_size)) {
        out.push_back("subgroup size " + std::to_string(sg) + " within [" + std::to_string(f.min_subgroup_size) + ", " +
                      std::to_string(f.max_subgroup_size) + "]");
      }
    }
  }
  return out;
}

}  // namespace lightloc::rt
