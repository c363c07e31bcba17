// Instance and device creation, validation messenger, host-device adoption.
#include "runtime/context.h"

#include "runtime/allocator.h"
#include "runtime/env.h"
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

// Mesa's lavapipe reads LP_NATIVE_VECTOR_WIDTH when the instance is created; set it only where
// the user has not (docs/environment.md).
void applyLavapipeWidth() {
  const std::string& width = environment().lavapipe_width;
  if (!width.empty()) setenv("LP_NATIVE_VECTOR_WIDTH", width.c_str(), 0);
}

}  // namespace

ContextOptions ContextOptions::fromEnvironment() {
  const Environment& env = environment();
  ContextOptions o;
  o.device = env.device;
  o.validation = env.validation;
  o.pipeline_cache = env.pipeline_cache;
  return o;
}

std::unique_ptr<Context> Context::create(const ContextOptions& options) {
  applyLavapipeWidth();
  const uint32_t device_index = selectDevice(listDevices(), options.device);
  std::unique_ptr<Context> ctx(new Context());
  ctx->options_ = options;
  const bool validate = options.validation;
  if (validate && !hasLayer("VK_LAYER_KHRONOS_validation")) {
    throw DeviceError("LIGHTLOC_VALIDATION=1 but VK_LAYER_KHRONOS_validation is not installed (apt-get install vulkan-validationlayers)");
  }
  VkApplicationInfo app{VK_STRUCTURE_TYPE_APPLICATION_INFO};
  app.pApplicationName = "lightloc";
  app.pEngineName = "LightLoc-VK";
  app.apiVersion = VK_API_VERSION_1_2;
  std::vector<const char*> layers, extensions;
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT};
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  messenger_info.pfnUserCallback = onValidationMessage;
  messenger_info.pUserData = ctx.get();
  VkInstanceCreateInfo info{VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO};
  info.pApplicationInfo = &app;
  if (validate) {
    layers.push_back("VK_LAYER_KHRONOS_validation");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    info.pNext = &messenger_info;  // also reports problems during instance creation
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
  ctx->initDevice(device_index);
  ctx->finishInit();
  return ctx;
}

void Context::initDevice(uint32_t device_index) {
  uint32_t count = 0;
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, nullptr));
  std::vector<VkPhysicalDevice> physical(count);
  LL_VK_CHECK(vkEnumeratePhysicalDevices(instance_, &count, physical.data()));
  if (device_index >= count) {
    throw InputError("Vulkan device index " + std::to_string(device_index) + " does not exist (" +
                     std::to_string(count) + " devices)");
  }
  physical_ = physical[device_index];
  description_ = describeDevice(physical_, device_index);

  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(physical_, &family_count, families.data());
  int chosen = -1;
  for (uint32_t f = 0; f < family_count; ++f) {
    if (!(families[f].queueFlags & VK_QUEUE_COMPUTE_BIT)) continue;
    if (chosen < 0 || (families[f].timestampValidBits > 0 && families[chosen].timestampValidBits == 0)) chosen = static_cast<int>(f);
  }
  if (chosen < 0) throw DeviceError("device '" + description_.name + "' has no compute queue");
  queue_family_ = static_cast<uint32_t>(chosen);
  if (families[queue_family_].timestampValidBits == 0) description_.limits.timestamp_period_ns = 0.0f;

  float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO};
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;

  VkPhysicalDeviceShaderAtomicInt64Features atomics{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES};
  atomics.shaderBufferInt64Atomics = description_.features.buffer_int64_atomics;
  VkPhysicalDevice16BitStorageFeatures storage16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES};
  storage16.storageBuffer16BitAccess = description_.features.storage_16bit;
  storage16.pNext = &atomics;
  VkPhysicalDeviceShaderFloat16Int8Features f16{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_FLOAT16_INT8_FEATURES};
  f16.shaderFloat16 = description_.features.shader_float16;
  f16.pNext = &storage16;
  VkPhysicalDeviceFeatures2 features{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2};
  features.features.shaderInt64 = description_.features.shader_int64;
  features.pNext = &f16;

  VkDeviceCreateInfo info{VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO};
  info.pNext = &features;
  info.queueCreateInfoCount = 1;
  info.pQueueCreateInfos = &queue_info;
  LL_VK_CHECK(vkCreateDevice(physical_, &info, nullptr, &device_));
  owns_device_ = true;
  vkGetDeviceQueue(device_, queue_family_, 0, &queue_);
}

std::unique_ptr<Context> Context::adopt(const ExternalDevice& external, const ContextOptions& options) {
  if (!external.instance || !external.physical_device || !external.device) {
    throw InputError("Context::adopt: the host's VkInstance, VkPhysicalDevice and VkDevice must all be set");
  }
  std::unique_ptr<Context> ctx(new Context());
  ctx->options_ = options;
  ctx->options_.validation = false;
  ctx->instance_ = external.instance;
  ctx->physical_ = external.physical_device;
  ctx->device_ = external.device;
  ctx->queue_family_ = external.queue_family;
  ctx->description_ = describeDevice(external.physical_device, 0);
  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_, &family_count, families.data());
  if (external.queue_family >= family_count || !(families[external.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT)) {
    throw InputError("Context::adopt: queue family " + std::to_string(external.queue_family) + " does not support compute");
  }
  if (families[external.queue_family].timestampValidBits == 0) ctx->description_.limits.timestamp_period_ns = 0.0f;
  // The host enabled whatever features it enabled; assume none of the optional ones.
  ctx->description_.features.buffer_int64_atomics = false;
  ctx->description_.features.shader_float16 = false;
  ctx->description_.features.storage_16bit = false;
  ctx->description_.features.shader_int64 = false;
  vkGetDeviceQueue(ctx->device_, external.queue_family, external.queue_index, &ctx->queue_);
  ctx->finishInit();
  return ctx;
}

void Context::finishInit() {
  if (!description_.features.subgroup_shuffle) {
    throw DeviceError("device '" + description_.name + "' lacks subgroup shuffle in compute shaders, which LightLoc-VK requires");
  }
  allocator_ = std::make_unique<Allocator>(device_, physical_, description_);
  pipelines_ = std::make_unique<PipelineCache>(*this);
}

Context::~Context() {
  // An adopted device may be busy with the host's rendering: wait only for our queue.
  if (owns_device_ && device_) vkDeviceWaitIdle(device_);
  else if (queue_) vkQueueWaitIdle(queue_);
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
