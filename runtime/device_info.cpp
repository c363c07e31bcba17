// Device description, listing and selection.
#include "runtime/device_info.h"

#include "base/error.h"
#include "runtime/device_requirements.h"
#include "runtime/lavapipe_width.h"
#include "runtime/memory_budget.h"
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

uint32_t instanceApiVersion() {
  uint32_t loader = VK_API_VERSION_1_0;
  auto enumerate =
      reinterpret_cast<PFN_vkEnumerateInstanceVersion>(vkGetInstanceProcAddr(nullptr, "vkEnumerateInstanceVersion"));
  if (enumerate) LL_VK_CHECK(enumerate(&loader));
  return std::min<uint32_t>(VK_MAKE_API_VERSION(0, VK_API_VERSION_MAJOR(loader), VK_API_VERSION_MINOR(loader), 0),
                            VK_API_VERSION_1_3);
}

static bool hasDeviceExtension(const std::vector<VkExtensionProperties>& exts, const char* name) {
  for (const auto& e : exts) {
    if (std::strcmp(e.extensionName, name) == 0) return true;
  }
  return false;
}

DeviceDescription describeDevice(VkPhysicalDevice physical, uint32_t index, uint32_t instance_api_version) {
  DeviceDescription d;
  VkPhysicalDeviceProperties base;
  vkGetPhysicalDeviceProperties(physical, &base);
  // Usable version: the device's, capped by the instance's (major.minor only).
  const uint32_t dev_version =
      VK_MAKE_API_VERSION(0, VK_API_VERSION_MAJOR(base.apiVersion), VK_API_VERSION_MINOR(base.apiVersion), 0);
  d.vk_api_version = std::min(dev_version, instance_api_version);
  uint32_t ext_count = 0;
  LL_VK_CHECK(vkEnumerateDeviceExtensionProperties(physical, nullptr, &ext_count, nullptr));
  std::vector<VkExtensionProperties> exts(ext_count);
  LL_VK_CHECK(vkEnumerateDeviceExtensionProperties(physical, nullptr, &ext_count, exts.data()));
  exts.resize(ext_count);
  d.has_ext_subgroup_size_control = hasDeviceExtension(exts, VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  d.has_ext_atomic_int64 = hasDeviceExtension(exts, VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
  d.has_ext_memory_budget = hasDeviceExtension(exts, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
  const bool v12 = d.vk_api_version >= VK_API_VERSION_1_2, v13 = d.vk_api_version >= VK_API_VERSION_1_3;
  const bool driver_props = v12 || hasDeviceExtension(exts, VK_KHR_DRIVER_PROPERTIES_EXTENSION_NAME);
  const bool size_control = v13 || d.has_ext_subgroup_size_control;
  const bool atomic64 = v12 || d.has_ext_atomic_int64;
  const bool f16 = v12 || hasDeviceExtension(exts, VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);

  VkPhysicalDeviceProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2};
  VkPhysicalDeviceSubgroupProperties subgroup{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES};
  VkPhysicalDeviceMaintenance3Properties m3{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES};
  VkPhysicalDeviceDriverProperties driver{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES};
  VkPhysicalDeviceSubgroupSizeControlProperties sg_props{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_PROPERTIES};
  props.pNext = &subgroup;
  subgroup.pNext = &m3;
  void** tail = &m3.pNext;
  if (driver_props) {
    *tail = &driver;
    tail = &driver.pNext;
  }
  if (size_control) {
    *tail = &sg_props;
    tail = &sg_props.pNext;
  }
  vkGetPhysicalDeviceProperties2(physical, &props);
  const VkPhysicalDeviceLimits& l = props.properties.limits;

  d.index = index;
  d.name = props.properties.deviceName;
  d.vk_type = props.properties.deviceType;
  d.type = typeName(d.vk_type);
  d.driver = driver_props ? std::string(driver.driverName) + " " + driver.driverInfo
                          : std::string("(driver properties not offered)");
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
  d.limits.max_shared_memory = l.maxComputeSharedMemorySize;
  for (int i = 0; i < 3; ++i) d.limits.max_workgroup_count[i] = l.maxComputeWorkGroupCount[i];
  d.limits.subgroup_size = subgroup.subgroupSize;
  d.limits.min_texel_offset_alignment = l.minTexelBufferOffsetAlignment;
  d.limits.min_storage_offset_alignment = l.minStorageBufferOffsetAlignment;
  d.limits.timestamp_period_ns = l.timestampComputeAndGraphics ? l.timestampPeriod : 0.0f;
  d.limits.max_memory_allocation = m3.maxMemoryAllocationSize;
  d.limits.max_memory_allocation_count = l.maxMemoryAllocationCount;

  VkPhysicalDeviceMemoryProperties mem;
  vkGetPhysicalDeviceMemoryProperties(physical, &mem);
  const std::vector<HeapBudget> budgets = queryHeapBudgets(physical, d.has_ext_memory_budget, {});
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h) {
    if (!(mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)) continue;
    if (mem.memoryHeaps[h].size <= d.limits.device_local_bytes) continue;
    d.limits.device_local_bytes = mem.memoryHeaps[h].size;
    d.limits.device_local_budget = budgets[h].budget > budgets[h].usage ? budgets[h].budget - budgets[h].usage : 0;
  }
  const VkMemoryPropertyFlags uma =
      VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT | VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  bool has_uma_type = false;
  for (uint32_t t = 0; t < mem.memoryTypeCount; ++t) {
    if ((mem.memoryTypes[t].propertyFlags & uma) == uma) has_uma_type = true;
  }
  d.unified_memory =
      has_uma_type && (d.vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU || d.vk_type == VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU);

  VkPhysicalDeviceFeatures2 feats{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  VkPhysicalDeviceShaderAtomicInt64Features atomics{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES};
  VkPhysicalDeviceShaderFloat16Int8Features f16_feats{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  VkPhysicalDeviceSubgroupSizeControlFeatures sg_feats{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  feats.pNext = &storage16;
  tail = &storage16.pNext;
  if (atomic64) {
    *tail = &atomics;
    tail = &atomics.pNext;
  }
  if (f16) {
    *tail = &f16_feats;
    tail = &f16_feats.pNext;
  }
  if (size_control) {
    *tail = &sg_feats;
    tail = &sg_feats.pNext;
  }
  vkGetPhysicalDeviceFeatures2(physical, &feats);
  DeviceFeatures& f = d.features;
  f.shader_int64 = feats.features.shaderInt64;
  f.buffer_int64_atomics = atomic64 && atomics.shaderBufferInt64Atomics;
  f.shader_float16 = f16 && f16_feats.shaderFloat16;
  f.storage_16bit = storage16.storageBuffer16BitAccess;
  f.subgroup_in_compute = (subgroup.supportedStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0;
  f.subgroup_operations = f.subgroup_in_compute ? subgroup.supportedOperations : 0;
  f.subgroup_shuffle = (f.subgroup_operations & VK_SUBGROUP_FEATURE_SHUFFLE_BIT) != 0;
  if (size_control) {
    f.subgroup_size_control = sg_feats.subgroupSizeControl;
    f.compute_full_subgroups = sg_feats.computeFullSubgroups;
    f.size_control_in_compute = (sg_props.requiredSubgroupSizeStages & VK_SHADER_STAGE_COMPUTE_BIT) != 0;
    f.min_subgroup_size = sg_props.minSubgroupSize;
    f.max_subgroup_size = sg_props.maxSubgroupSize;
    f.max_compute_workgroup_subgroups = sg_props.maxComputeWorkgroupSubgroups;
  }
  return d;
}

std::vector<DeviceDescription> listDevices() {
  applyLavapipeWidth();  // before the first instance: lavapipe reads it once per process
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "lightloc-devices";
  app.apiVersion = instanceApiVersion();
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
    for (uint32_t i = 0; i < count; ++i) out.push_back(describeDevice(physical[i], i, app.apiVersion));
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
    throw DeviceError(
        "no Vulkan device found: install a driver (on a CPU-only machine: mesa-vulkan-drivers for lavapipe)");
  }
  std::string names;
  for (const auto& d : devices) names += "\n  " + std::to_string(d.index) + ": " + d.name + " (" + d.type + ")";
  if (selector.empty()) {
    // Rank usable devices above unusable ones, then by type.
    auto rank = [](const DeviceDescription& d) {
      return (missingRequirements(d).empty() ? 8 : 0) + typeRank(d.vk_type);
    };
    uint32_t best = 0;
    for (uint32_t i = 1; i < devices.size(); ++i) {
      if (rank(devices[i]) > rank(devices[best])) best = i;
    }
    return best;
  }
  if (std::all_of(selector.begin(), selector.end(),
                  [](char c) { return std::isdigit(static_cast<unsigned char>(c)); })) {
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
