// Instance and device creation, validation messenger, host-device adoption.
#include "runtime/context.h"

#include "runtime/allocator.h"
#include "runtime/device_requirements.h"
#include "runtime/env.h"
#include "runtime/host_pages.h"
#include "runtime/kernel_profile.h"
#include "runtime/lavapipe_width.h"
#include "runtime/pipeline.h"
#include "runtime/vk_check.h"

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

namespace lightloc::rt {

namespace {

VKAPI_ATTR VkBool32 VKAPI_CALL onValidationMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  const char* level = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error" : "warning";
  std::fprintf(stderr, "[vulkan validation %s] %s\n", level, data->pMessage);
  static_cast<Context*>(user)->recordValidationMessage();
  return VK_FALSE;
}

bool hasLayer(const char* name) {
  uint32_t count = 0;
  LL_VK_CHECK(vkEnumerateInstanceLayerProperties(&count, nullptr));
  std::vector<VkLayerProperties> layers(count);
  LL_VK_CHECK(vkEnumerateInstanceLayerProperties(&count, layers.data()));
  for (const auto& l : layers) {
    if (std::strcmp(l.layerName, name) == 0) return true;
  }
  return false;
}

}  // namespace

ContextOptions ContextOptions::fromEnvironment() {
  const Environment& env = environment();
  ContextOptions o;
  o.device = env.device;
  o.validation = env.validation;
  o.sync_validation = env.sync_validation;
  o.pipeline_cache = env.pipeline_cache;
  o.kernels = env.kernels;
  o.memory_limit_mib = env.memory_limit_mib;
  o.huge_pages = env.huge_pages;
  return o;
}

std::unique_ptr<Context> Context::create(const ContextOptions& options) {
  applyLavapipeWidth();
  const std::vector<DeviceDescription> devices = listDevices();
  const uint32_t device_index = selectDevice(devices, options.device);
  // Refuse at device choice, naming the device and everything it lacks, not at first use.
  if (const auto missing = missingRequirements(devices[device_index]); !missing.empty()) {
    throw DeviceError("device '" + devices[device_index].name + "' cannot run LightLoc-VK; it lacks " +
                      joinReasons(missing) + " (`lightloc devices` lists every device and what it lacks)");
  }
  kernelProfile(devices[device_index], options.kernels);  // an unknown LIGHTLOC_KERNELS fails here, not mid-run
  std::unique_ptr<Context> ctx(new Context());
  ctx->options_ = options;
  const bool validate = options.validation;
  if (validate && !hasLayer("VK_LAYER_KHRONOS_validation")) {
    throw DeviceError(
        "LIGHTLOC_VALIDATION=1 but VK_LAYER_KHRONOS_validation is not installed (apt-get install "
        "vulkan-validationlayers)");
  }
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "lightloc";
  app.pEngineName = "LightLoc-VK";
  app.apiVersion = instanceApiVersion();
  std::vector<const char*> layers, extensions;
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType =
      VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  messenger_info.pfnUserCallback = onValidationMessage;
  messenger_info.pUserData = ctx.get();
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  // sync_validation (LIGHTLOC_SYNC_VALIDATION=1) adds the layer's synchronization validation (hazards between
  // commands and submits that lavapipe forgives); VK_EXT_validation_features comes with the layer.
  const VkValidationFeatureEnableEXT sync_enable = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  VkValidationFeaturesEXT validation_features{VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT};
  validation_features.enabledValidationFeatureCount = 1;
  validation_features.pEnabledValidationFeatures = &sync_enable;
  if (validate) {
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    info.pNext = &messenger_info;  // also reports problems during instance creation
    if (options.sync_validation) {
      extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
      validation_features.pNext = &messenger_info;  // messenger_info is reused alone below
      info.pNext = &validation_features;
    }
  }
  info.enabledLayerCount = static_cast<uint32_t>(layers.size());
  info.ppEnabledLayerNames = layers.data();
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  LL_VK_CHECK(vkCreateInstance(&info, nullptr, &ctx->instance_));
  ctx->owns_instance_ = true;
  if (validate) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(ctx->instance_, "vkCreateDebugUtilsMessengerEXT"));
    if (!create) throw DeviceError("vkCreateDebugUtilsMessengerEXT is not available");
    LL_VK_CHECK(create(ctx->instance_, &messenger_info, nullptr, &ctx->messenger_));
  }
  ctx->initDevice(device_index, app.apiVersion);
  ctx->finishInit();
  return ctx;
}

void Context::initDevice(uint32_t device_index, uint32_t instance_api_version) {
  uint32_t count = 0;
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, nullptr));
  std::vector<VkPhysicalDevice> physical(count);
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, physical.data()));
  if (device_index >= count) {
    throw InputError("Vulkan device index " + std::to_string(device_index) + " does not exist (" +
                     std::to_string(count) + " devices)");
  }
  physical_ = physical[device_index];
  description_ = describeDevice(physical_, device_index, instance_api_version);

  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, families.data());
  int chosen = -1;
  for (uint32_t f = 0; f < family_count; ++f) {
    if (!(families[f].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    if (chosen < 0 || (families[f].timestampValidBits > 0 && families[chosen].timestampValidBits == 0))
      chosen = static_cast<int>(f);
  }
  if (chosen < 0) throw DeviceError("device '" + description_.name + "' has no compute queue");
  queue_family_ = static_cast<uint32_t>(chosen);
  if (families[queue_family_].timestampValidBits == 0) description_.limits.timestamp_period_ns = 0.0f;

  float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;

  // Enable what the shaders need (runtime/device_requirements.h), nothing else; structures and
  // extensions only where the device's usable version needs them.
  const DeviceRequirements& needs = shaderRequirements();
  const bool v12 = description_.vk_api_version >= VK_API_VERSION_1_2;
  const bool v13 = description_.vk_api_version >= VK_API_VERSION_1_3;
  std::vector<const char*> extensions;
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  features.features.shaderInt64 = needs.shader_int64;
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  storage16.storageBuffer16BitAccess = needs.storage_16bit;
  VkPhysicalDeviceShaderAtomicInt64Features atomics{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES};
  atomics.shaderBufferInt64Atomics = needs.buffer_int64_atomics;
  VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  f16.shaderFloat16 = needs.shader_float16;
  VkPhysicalDeviceSubgroupSizeControlFeatures size_control{
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_SIZE_CONTROL_FEATURES};
  size_control.subgroupSizeControl = needs.full_subgroups;
  size_control.computeFullSubgroups = needs.full_subgroups;
  features.pNext = &storage16;
  void** tail = &storage16.pNext;
  if (needs.buffer_int64_atomics) {
    *tail = &atomics;
    tail = &atomics.pNext;
    if (!v12) extensions.push_back(VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
  }
  if (needs.shader_float16) {
    *tail = &f16;
    tail = &f16.pNext;
    if (!v12) extensions.push_back(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
  }
  if (needs.full_subgroups) {
    *tail = &size_control;
    tail = &size_control.pNext;
    if (!v13) extensions.push_back(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  }

  // Optional: without it the allocator estimates each heap's budget from its size.
  if (description_.has_ext_memory_budget) extensions.push_back(VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);

  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.pNext = &features;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue_info;
  info.enabledExtensionCount = static_cast<uint32_t>(extensions.size());
  info.ppEnabledExtensionNames = extensions.data();
  LL_VK_CHECK(vkCreateDevice(physical_, &info, nullptr, &device_));
  owns_device_ = true;
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
}

void Context::finishInit() {
  // Only where device memory is the process's own anonymous memory; a GPU's mapping is the driver's.
  const HugePages pages = parseHugePages(options_.huge_pages, "LIGHTLOC_HUGE_PAGES");
  const bool huge_pages = description_.type == "cpu" && pages == HugePages::Auto;
  allocator_ =
      std::make_unique<Allocator>(device_, physical_, description_, options_.memory_limit_mib << 20, huge_pages);
  pipelines_ = std::make_unique<PipelineCache>(*this);
}

Context::~Context() {
  // An adopted device may be busy with the host's rendering: wait only for our queue.
  if (owns_device_ && device_)
    vkDeviceWaitIdle(device_);
  else if (queue_)
    vkQueueWaitIdle(queue_);
  pipelines_.reset();
  allocator_.reset();
  if (owns_device_ && device_) vkDestroyDevice(device_, nullptr);
  if (messenger_) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance_, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance_, messenger_, nullptr);
  }
  if (owns_instance_ && instance_) vkDestroyInstance(instance_, nullptr);
}

}  // namespace lightloc::rt
