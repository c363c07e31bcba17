// What LightLoc-VK knows about a physical device: identity, limits it enforces, features it uses.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::rt {

// Limits every launcher checks before it binds or dispatches.
struct DeviceLimits {
  uint64_t max_storage_buffer_range = 0;              // bytes of one storage-buffer binding (128 MiB on lavapipe)
  uint64_t max_texel_buffer_elements = 0;             // texels of one texel-buffer binding
  uint64_t max_memory_allocation = 0;                 // bytes of one VkDeviceMemory
  uint32_t max_memory_allocation_count = UINT32_MAX;  // live VkDeviceMemory objects (4,096 on many drivers)
  uint64_t device_local_bytes = 0;                    // size of the largest device-local heap
  uint64_t device_local_budget = 0;  // of it, what is free to this process when described (runtime/memory_budget.h)
  uint32_t max_workgroup_count[3] = {0, 0, 0};
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_shared_memory = 0;  // bytes of shared memory per workgroup (maxComputeSharedMemorySize)
  uint32_t max_push_constants = 0;
  uint32_t subgroup_size = 0;  // queried, never assumed (8 or 16 on lavapipe, 32 NVIDIA)
  uint64_t min_texel_offset_alignment = 0;
  uint64_t min_storage_offset_alignment = 0;
  float timestamp_period_ns = 0.0f;  // 0 when the queue has no timestamps
};

// Features as the device reports them (or, for an adopted device, as the host enabled them).
// LightLoc-VK's requirements on them are in runtime/device_requirements.h.
struct DeviceFeatures {
  bool shader_int64 = false;
  bool buffer_int64_atomics = false;
  bool shader_float16 = false;
  bool storage_16bit = false;
  bool subgroup_shuffle = false;         // SHUFFLE in compute shaders (kept for callers)
  bool subgroup_in_compute = false;      // supportedStages holds COMPUTE
  uint32_t subgroup_operations = 0;      // VkSubgroupFeatureFlags (supportedOperations)
  bool subgroup_size_control = false;    // subgroupSizeControl (1.3 core or VK_EXT_subgroup_size_control)
  bool compute_full_subgroups = false;   // computeFullSubgroups
  bool size_control_in_compute = false;  // requiredSubgroupSizeStages holds COMPUTE
  uint32_t min_subgroup_size = 0, max_subgroup_size = 0;
  uint32_t max_compute_workgroup_subgroups = 0;
};

// One physical device as listed by `lightloc devices`.
struct DeviceDescription {
  uint32_t index = 0;
  std::string name;
  std::string type;    // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;  // driver name and version info
  std::string api_version;
  uint32_t vk_api_version = 0;  // VkPhysicalDeviceProperties::apiVersion
  // Device extensions LightLoc-VK may use that the device offers (VK_EXT_subgroup_size_control,
  // VK_KHR_shader_atomic_int64 on 1.1 devices, VK_EXT_memory_budget).
  bool has_ext_subgroup_size_control = false;
  bool has_ext_atomic_int64 = false;
  bool has_ext_memory_budget = false;  // VK_EXT_memory_budget: heap budgets that count other processes
  uint32_t vendor_id = 0, device_id = 0;
  VkPhysicalDeviceType vk_type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  bool unified_memory = false;  // device-local memory is host-visible (CPU, integrated, ReBAR)
  DeviceLimits limits;
  DeviceFeatures features;
  uint8_t pipeline_cache_uuid[VK_UUID_SIZE] = {};
};

// The Vulkan version LightLoc-VK asks for: 1.3, or what the loader offers when that is less.
uint32_t instanceApiVersion();

// Reads the description of `physical` (index = its position in vkEnumeratePhysicalDevices);
// structures of Vulkan 1.2/1.3 or of extensions are chained only where the device's usable version
// (min of its own and `instance_api_version`) or its extensions provide them.
DeviceDescription describeDevice(VkPhysicalDevice physical, uint32_t index,
                                 uint32_t instance_api_version = VK_API_VERSION_1_3);

// Lists every Vulkan device of the system (creates and destroys a temporary instance).
std::vector<DeviceDescription> listDevices();

// Picks a device: `selector` is an index or a case-insensitive name substring; empty picks the
// best device that can run LightLoc-VK (discrete > integrated > virtual > CPU; any device when none
// can, so that Context::create names what is missing). Throws InputError naming the devices when
// none match.
uint32_t selectDevice(const std::vector<DeviceDescription>& devices, const std::string& selector);

}  // namespace lightloc::rt
