// The adopt tests' host: plain Vulkan, as an application would write it.
#include "tests/support/host_device.h"

#include "base/error.h"
#include "runtime/env.h"
#include "runtime/vk_check.h"

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

namespace lightloc::test {

namespace {

VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT, VkDebugUtilsMessageTypeFlagsEXT,
                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  std::fprintf(stderr, "[host validation] %s\n", data->pMessage);
  static_cast<HostDevice*>(user)->countMessage();
  return VK_FALSE;
}

}  // namespace

HostDevice::HostDevice(uint32_t api_version, const rt::HostEnabledFeatures& enable) : enabled_(enable) {
  enabled_.api_version = api_version;
  const bool validate = rt::environment().validation;
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "host-renderer";
  app.apiVersion = api_version;
  VkDebugUtilsMessengerCreateInfoEXT mi{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  mi.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  mi.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  mi.pfnUserCallback = onMessage;
  mi.pUserData = this;
  const char* layer = "VK_LAYER_KHRONOS_validation";
  const char* instance_exts[] = {VK_EXT_DEBUG_UTILS_EXTENSION_NAME, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME};
  const VkValidationFeatureEnableEXT sync = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT vf{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  vf.enabledValidationFeatureCount = 1;
  vf.pEnabledValidationFeatures = &sync;
  vf.pNext = &mi;
  VkInstanceCreateInfo ii{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  ii.pApplicationInfo = &app;
  if (validate) {
    const bool with_sync = rt::environment().sync_validation;
    ii.pNext = with_sync ? static_cast<const void*>(&vf) : &mi;
    ii.enabledLayerCount = 1;
    ii.ppEnabledLayerNames = &layer;
    ii.enabledExtensionCount = with_sync ? 2 : 1;
    ii.ppEnabledExtensionNames = instance_exts;
  }
  LL_VK_CHECK(vkCreateInstance(&ii, nullptr, &instance_));
  if (validate) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) throw Error("vkCreateDebugUtilsMessengerEXT is not available");
    LL_VK_CHECK(create(instance_, &mi, nullptr, &messenger_));
  }
  uint32_t n = 0;
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &n, nullptr));
  std::vector<VkPhysicalDevice> all(n);
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &n, all.data()));
  if (n == 0) throw DeviceError("no Vulkan device");
  physical_ = all[0];
  for (VkPhysicalDevice p : all) {
    VkPhysicalDeviceProperties props;
    vkGetPhysicalDeviceProperties(p, &props);
    if (std::strstr(props.deviceName, "llvmpipe")) physical_ = p;
  }
  uint32_t fc = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &fc, nullptr);
  std::vector<VkQueueFamilyProperties> families(fc);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &fc, families.data());
  while (family_ < fc && !(families[family_].queueFlags & VK_QUEUE_COMPUTE_BIT)) ++family_;
  if (family_ == fc) throw DeviceError("no compute queue");

  float prio = 1.0f;
  VkDeviceQueueCreateInfo qi{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  qi.queueFamilyIndex = family_;
  qi.queueCount = 1;
  qi.pQueuePriorities = &prio;
  // A renderer chains the per-feature structures it needs.
  VkPhysicalDeviceFeatures2 f2{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  f2.features.shaderInt64 = enable.shader_int64;
  VkPhysicalDeviceShaderAtomicInt64Features atomics{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES};
  atomics.shaderBufferInt64Atomics = enable.buffer_int64_atomics;
  VkPhysicalDeviceSubgroupSizeControlFeatures size{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  size.subgroupSizeControl = enable.subgroup_size_control;
  size.computeFullSubgroups = enable.compute_full_subgroups;
  VkPhysicalDevice16BitStorageFeatures s16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  s16.storageBuffer16BitAccess = enable.storage_16bit;
  f2.pNext = &s16;
  void** tail = &s16.pNext;
  if (enable.buffer_int64_atomics) {
    *tail = &atomics;
    tail = &atomics.pNext;
  }
  if (enable.subgroup_size_control || enable.compute_full_subgroups) {
    *tail = &size;
    tail = &size.pNext;
  }
  std::vector<const char*> exts;
  for (const auto& e : enable.extensions) exts.push_back(e.c_str());
  VkDeviceCreateInfo di{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  di.pNext = &f2;
  di.queueCreateInfoCount = 1;
  di.pQueueCreateInfos = &qi;
  di.enabledExtensionCount = static_cast<uint32_t>(exts.size());
  di.ppEnabledExtensionNames = exts.data();
  LL_VK_CHECK(vkCreateDevice(physical_, &di, nullptr, &device_));
}

HostDevice::~HostDevice() {
  if (device_) vkDestroyDevice(device_, nullptr);
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (instance_) vkDestroyInstance(instance_, nullptr);
}

rt::ExternalDevice HostDevice::external() const {
  rt::ExternalDevice e;
  e.instance = instance_;
  e.physical_device = physical_;
  e.device = device_;
  e.queue_family = family_;
  e.queue_index = 0;
  e.enabled = enabled_;
  return e;
}

}  // namespace lightloc::test
