// What LightLoc-VK knows about a physical device: identity, limits it enforces, features it uses.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::rt {

// Limits every launcher checks before it binds or dispatches.
struct DeviceLimits {
  uint64_t max_storage_buffer_range = 0;   // bytes of one storage-buffer binding (128 MiB on lavapipe)
  uint64_t max_texel_buffer_elements = 0;  // texels of one texel-buffer binding
  uint64_t max_memory_allocation = 0;      // bytes of one VkDeviceMemory
  uint64_t device_local_bytes = 0;         // size of the largest device-local heap
  uint32_t max_workgroup_count[3] = {0, 0, 0};
  uint32_t max_workgroup_invocations = 0;
  uint32_t max_push_constants = 0;
  uint32_t subgroup_size = 0;              // queried, never assumed (8 or 16 on lavapipe, 32 NVIDIA)
  uint64_t min_texel_offset_alignment = 0;
  uint64_t min_storage_offset_alignment = 0;
  float timestamp_period_ns = 0.0f;        // 0 when the queue has no timestamps
};

// Optional features the runtime enables when present.
struct DeviceFeatures {
  bool shader_int64 = false;
  bool buffer_int64_atomics = false;
  bool shader_float16 = false;
  bool storage_16bit = false;
  bool subgroup_shuffle = false;
};

// One physical device as listed by `lightloc devices`.
struct DeviceDescription {
  uint32_t index = 0;
  std::string name;
  std::string type;     // "discrete", "integrated", "virtual", "cpu", "other"
  std::string driver;   // driver name and version info
  std::string api_version;
  uint32_t vendor_id = 0, device_id = 0;
  VkPhysicalDeviceType vk_type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  bool unified_memory = false;  // device-local memory is host-visible (CPU, integrated, ReBAR)
  DeviceLimits limits;
  DeviceFeatures features;
  uint8_t pipeline_cache_uuid[VK_UUID_SIZE] = {};
};

// Reads the description of `physical` (index = its position in vkEnumeratePhysicalDevices).
DeviceDescription describeDevice(VkPhysicalDevice physical, uint32_t index);

// Lists every Vulkan device of the system (creates and destroys a temporary instance).
std::vector<DeviceDescription> listDevices();

// Picks a device: `selector` is an index or a case-insensitive name substring; empty picks the
// best (discrete > integrated > virtual > CPU). Throws InputError naming the devices when none match.
uint32_t selectDevice(const std::vector<DeviceDescription>& devices, const std::string& selector);

}  // namespace lightloc::rt
