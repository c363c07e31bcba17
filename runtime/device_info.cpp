// Device description, listing and selection.
#include "runtime/device_info.h"

#include "runtime/error.h"
#include "runtime/vk_check.h"

#include <algorithm>
#include <cctype>
#include <cstring>

namespace lightloc::rt {

static std::string typeName(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return "discrete";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return "integrated";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return "virtual";
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return "cpu";
    default: return "other";
  }
}

static int typeRank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

DeviceDescription describeDevice(VkPhysicalDevice physical, uint32_t index) {
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  subgroup.pNext = &driver;
  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props.pNext = &subgroup;
  vkGetPhysicalDeviceProperties2(physical, &props);
  const VkPhysicalDeviceLimits& l = props.properties.limits;

  DeviceDescription d;
  d.index = index;
  d.name = props.properties.deviceName;
  d.vk_type = props.properties.deviceType;
  d.type = typeName(d.vk_type);
  d.driver = std::string(driver.driverName) + " " + driver.driverInfo;
  uint32_t v = props.properties.apiVersion;
  d.api_version = std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
                  std::to_string(VK_API_VERSION_PATCH(v));
  d.vendor_id = props.properties.vendorID;
  d.device_id = props.properties.deviceID;
  std::memcpy(d.pipeline_cache_uuid, props.properties.pipelineCacheUUID, VK_UUID_SIZE);

  d.limits.max_storage_buffer_range = l.maxStorageBufferRange;
  d.limits.max_texel_buffer_elements = l.maxTexelBufferElements;
  d.limits.max_push_constants = l.maxPushConstantsSize;
  d.limits.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  for (int i = 0; i < 3; ++i) d.limits.max_workgroup_count[i] = l.maxComputeWorkGroupCount[i];
  d.limits.subgroup_size = subgroup.subgroupSize;
  d.limits.min_texel_offset_alignment = l.minTexelBufferOffsetAlignment;
  d.limits.min_storage_offset_alignment = l.minStorageBufferOffsetAlignment;
  d.limits.timestamp_period_ns = l.timestampComputeAndGraphics ? l.timestampPeriod : 0.0f;

  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceProperties2 props_m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  props_m3.pNext = &m3;
  vkGetPhysicalDeviceProperties2(physical, &props_m3);
  d.limits.max_memory_allocation = m3.maxMemoryAllocationSize;

  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(physical, &mem);
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h) {
    if (mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)
      d.limits.device_local_bytes = std::max<uint64_t>(d.limits.device_local_bytes, mem.memoryHeaps[h].size);
  }
  const VkMemoryPropertyFlags uma = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT |
                                    VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  bool has_uma_type = false;
  for (uint32_t t = 0; t < mem.memoryTypeCount; ++t) {
    if ((mem.memoryTypes[t].propertyFlags & uma) == uma) has_uma_type = true;
  }
  d.unified_memory = has_uma_type && (d.vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU ||
                                      d.vk_type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU);

  VkPhysicalDeviceShaderAtomicInt64Features atomics{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES};
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  storage16.pNext = &atomics;
  VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  f16.pNext = &storage16;
  VkPhysicalDeviceFeatures2 feats{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  feats.pNext = &f16;
  vkGetPhysicalDeviceFeatures2(physical, &feats);
  d.features.shader_int64 = feats.features.shaderInt64;
  d.features.buffer_int64_atomics = atomics.shaderBufferInt64Atomics;
  d.features.shader_float16 = f16.shaderFloat16;
  d.features.storage_16bit = storage16.storageBuffer16BitAccess;
  d.features.subgroup_shuffle = (subgroup.supportedOperations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT) &&
                                (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT);
  return d;
}

std::vector<DeviceDescription> listDevices() {
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "lightloc-devices";
  app.apiVersion = VK_API_VERSION_1_2;
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  VkInstance instance = VK_NULL_HANDLE;
  LL_VK_CHECK(vkCreateInstance(&info, nullptr, &instance));
  std::vector<DeviceDescription> out;
  try {
    uint32_t count = 0;
    LL_VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
    std::vector<VkPhysicalDevice> physical(count);
    LL_VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, physical.data()));
    for (uint32_t i = 0; i < count; ++i) out.push_back(describeDevice(physical[i], i));
  } catch (...) {
    vkDestroyInstance(instance, nullptr);
    throw;
  }
  vkDestroyInstance(instance, nullptr);
  return out;
}

static std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

uint32_t selectDevice(const std::vector<DeviceDescription>& devices, const std::string& selector) {
  if (devices.empty()) {
    throw DeviceError("no Vulkan device found: install a driver (on a CPU-only machine: mesa-vulkan-drivers for lavapipe)");
  }
  std::string names;
  for (const auto& d : devices) names += "\n  " + std::to_string(d.index) + ": " + d.name + " (" + d.type + ")";
  if (selector.empty()) {
    uint32_t best = 0;
    for (uint32_t i = 1; i < devices.size(); ++i) {
      if (typeRank(devices[i].vk_type) > typeRank(devices[best].vk_type)) best = i;
    }
    return best;
  }
  if (std::all_of(selector.begin(), selector.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
    unsigned long idx = std::stoul(selector);
    if (idx >= devices.size()) {
      throw InputError("LIGHTLOC_DEVICE=" + selector + ": there are only " + std::to_string(devices.size()) +
                       " Vulkan devices:" + names);
    }
    return static_cast<uint32_t>(idx);
  }
  for (const auto& d : devices) {
    if (lower(d.name).find(lower(selector)) != std::string::npos) return d.index;
  }
  throw InputError("LIGHTLOC_DEVICE=" + selector + " matches no Vulkan device; available:" + names);
}

}  // namespace lightloc::rt
