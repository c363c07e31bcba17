// Context::adopt: wrapping a host application's device after checking what the host enabled.
#include "runtime/context.h"

#include "runtime/allocator.h"
#include "runtime/pipeline.h"

#include "base/error.h"
#include "runtime/device_requirements.h"
#include "runtime/kernel_profile.h"

#include <algorithm>
#include <vector>

namespace lightloc::rt {

namespace {

bool enabledExtension(const HostEnabledFeatures& h, const char* name) {
  return std::find(h.extensions.begin(), h.extensions.end(), name) != h.extensions.end();
}

// The device as the host made it: a feature counts only where the device has it and the host
// enabled it; an extension only where the host enabled it; the version is capped by the instance's.
DeviceDescription asEnabled(DeviceDescription d, const HostEnabledFeatures& h) {
  const uint32_t host_version =
      VK_MAKE_API_VERSION(0, VK_API_VERSION_MAJOR(h.api_version), VK_API_VERSION_MINOR(h.api_version), 0);
  d.vk_api_version = std::min(d.vk_api_version, host_version);
  d.has_ext_subgroup_size_control = enabledExtension(h, VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  d.has_ext_atomic_int64 = enabledExtension(h, VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
  d.has_ext_memory_budget = enabledExtension(h, VK_EXT_MEMORY_BUDGET_EXTENSION_NAME);
  DeviceFeatures& f = d.features;
  f.shader_int64 = f.shader_int64 && h.shader_int64;
  f.buffer_int64_atomics = f.buffer_int64_atomics && h.buffer_int64_atomics && hasAtomicInt64Api(d);
  f.subgroup_size_control = f.subgroup_size_control && h.subgroup_size_control;
  f.compute_full_subgroups = f.compute_full_subgroups && h.compute_full_subgroups;
  f.storage_16bit = f.storage_16bit && h.storage_16bit;
  f.shader_float16 = f.shader_float16 && h.shader_float16;
  return d;
}

}  // namespace

HostEnabledFeatures requiredHostFeatures(VkPhysicalDevice physical, uint32_t api_version) {
  const DeviceDescription d = describeDevice(physical, 0, api_version);
  const DeviceRequirements& needs = shaderRequirements();
  HostEnabledFeatures h;
  h.api_version = api_version;
  h.shader_int64 = needs.shader_int64;
  h.buffer_int64_atomics = needs.buffer_int64_atomics;
  h.subgroup_size_control = needs.full_subgroups;
  h.compute_full_subgroups = needs.full_subgroups;
  h.storage_16bit = needs.storage_16bit;
  h.shader_float16 = needs.shader_float16;
  if (needs.buffer_int64_atomics && d.vk_api_version < VK_API_VERSION_1_2)
    h.extensions.push_back(VK_KHR_SHADER_ATOMIC_INT64_EXTENSION_NAME);
  if (needs.shader_float16 && d.vk_api_version < VK_API_VERSION_1_2)
    h.extensions.push_back(VK_KHR_SHADER_FLOAT16_INT8_EXTENSION_NAME);
  if (needs.full_subgroups && d.vk_api_version < VK_API_VERSION_1_3)
    h.extensions.push_back(VK_EXT_SUBGROUP_SIZE_CONTROL_EXTENSION_NAME);
  return h;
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
  ctx->description_ =
      asEnabled(describeDevice(external.physical_device, 0, external.enabled.api_version), external.enabled);
  if (const auto missing = missingRequirements(ctx->description_); !missing.empty()) {
    throw DeviceError("Context::adopt: device '" + ctx->description_.name +
                      "' was not created with what LightLoc-VK needs; missing: " + joinReasons(missing) +
                      " (enable them in VkDeviceCreateInfo and declare them in ExternalDevice::enabled; "
                      "rt::requiredHostFeatures lists them)");
  }
  kernelProfile(ctx->description_, options.kernels);  // an unknown kernel family fails here
  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(ctx->physical_, &family_count, families.data());
  if (external.queue_family >= family_count || !(families[external.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT)) {
    throw InputError("Context::adopt: queue family " + std::to_string(external.queue_family) +
                     " does not support compute");
  }
  if (external.queue_index >= families[external.queue_family].queueCount) {
    throw InputError("Context::adopt: queue " + std::to_string(external.queue_index) + " of family " +
                     std::to_string(external.queue_family) + " does not exist");
  }
  if (families[external.queue_family].timestampValidBits == 0) ctx->description_.limits.timestamp_period_ns = 0.0f;
  vkGetDeviceQueue(ctx->device_, external.queue_family, external.queue_index, &ctx->queue_);
  ctx->finishInit();
  return ctx;
}

}  // namespace lightloc::rt
