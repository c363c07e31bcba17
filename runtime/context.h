// The Vulkan context: instance, chosen device, compute queue, memory allocator and pipeline cache.
// Either created by LightLoc-VK (device chosen by LIGHTLOC_DEVICE) or adopted from a host
// application that already renders with Vulkan, in which case the host keeps ownership.
#pragma once

#include "runtime/device_info.h"

#include <vulkan/vulkan.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace lightloc::rt {

class Allocator;
class PipelineCache;

// What a host application enabled when it created its instance and VkDevice. Context::adopt
// checks it against LightLoc-VK's needs (runtime/device_requirements.h; `requiredHostFeatures`
// lists them) and refuses, naming what is missing; LightLoc-VK uses nothing it is not told of.
struct HostEnabledFeatures {
  uint32_t api_version = VK_API_VERSION_1_1;  // VkApplicationInfo::apiVersion of the host's instance
  bool shader_int64 = false;                  // VkPhysicalDeviceFeatures::shaderInt64
  bool buffer_int64_atomics = false;          // shaderBufferInt64Atomics (1.2 core / VK_KHR_shader_atomic_int64)
  bool subgroup_size_control = false;         // subgroupSizeControl (1.3 core / VK_EXT_subgroup_size_control)
  bool compute_full_subgroups = false;        // computeFullSubgroups (same structure)
  bool storage_16bit = false;                 // storageBuffer16BitAccess
  bool shader_float16 = false;                // shaderFloat16
  // Optional: list VK_EXT_memory_budget in `extensions` when the host enabled it, and LightLoc-VK
  // keeps within the budget the driver reports (host's rendering included); else it estimates.
  std::vector<std::string> extensions;  // VkDeviceCreateInfo::ppEnabledExtensionNames
};

// Handles of a host application's Vulkan objects; the host keeps them alive for the Context's life.
// The device must have been created with Vulkan 1.1+, a queue family supporting compute, and the
// features `enabled` declares. The host must not submit to the same VkQueue while LightLoc-VK
// does (queueMutex() only orders LightLoc-VK's own threads).
struct ExternalDevice {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  uint32_t queue_family = 0;
  uint32_t queue_index = 0;
  HostEnabledFeatures enabled;
};

// What a host must enable on `physical` for Context::adopt to accept it (features and, below the
// Vulkan versions that made them core, the extensions); `api_version` is the host instance's.
HostEnabledFeatures requiredHostFeatures(VkPhysicalDevice physical, uint32_t api_version);

// How to create a context; defaults come from the environment (runtime/env.h).
struct ContextOptions {
  std::string device;            // index or name substring; "" = best device
  bool validation = false;       // Khronos validation layer + debug messenger
  bool sync_validation = false;  // also the layer's synchronization validation (with validation only)
  std::string pipeline_cache;    // directory of the on-disk pipeline cache; "" or "off" = none
  std::string kernels;  // kernel family: "auto" or "" (by device type), "gpu", "cpu" (runtime/kernel_profile.h)
  // Cap on the device memory LightLoc-VK allocates, in MiB (0 = none; each heap's budget applies
  // anyway): for a robot whose GPU also renders.
  uint64_t memory_limit_mib = 0;
  // "auto" or "": device memory that is host memory (CPU devices) asks for transparent huge pages;
  // "off": never (runtime/host_pages.h).
  std::string huge_pages;
  // The options the LIGHTLOC_* environment variables ask for.
  static ContextOptions fromEnvironment();
};

class Context {
 public:
  // Creates an instance and device with `options` (by default from the environment).
  static std::unique_ptr<Context> create(const ContextOptions& options = ContextOptions::fromEnvironment());
  // Wraps a host application's device; destroys none of the host's handles. The pipeline cache
  // directory comes from `options`; validation is the host's business.
  static std::unique_ptr<Context> adopt(const ExternalDevice& external,
                                        const ContextOptions& options = ContextOptions::fromEnvironment());
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  VkInstance instance() const { return instance_; }
  VkPhysicalDevice physicalDevice() const { return physical_; }
  VkDevice device() const { return device_; }
  VkQueue queue() const { return queue_; }
  uint32_t queueFamily() const { return queue_family_; }
  const DeviceDescription& description() const { return description_; }
  const DeviceLimits& limits() const { return description_.limits; }
  // True on lavapipe (llvmpipe): launchers pick CPU-friendly tile sizes.
  bool isLavapipe() const { return description_.vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU; }

  Allocator& allocator() { return *allocator_; }
  PipelineCache& pipelines() { return *pipelines_; }
  // Serializes queue submissions from several threads (Vulkan requires external sync on a queue).
  std::mutex& queueMutex() { return queue_mutex_; }
  // Queue submits made through this context so far (streams and one-off transfers): what a frame
  // costs in submits is the difference around it (lightloc eval reports it per frame).
  uint64_t submits() const { return submits_.load(); }
  // Called by the runtime after each successful vkQueueSubmit.
  void countSubmit() { submits_.fetch_add(1); }

  // The options the context was created with.
  const ContextOptions& options() const { return options_; }

  // Number of validation-layer warnings and errors seen so far (tests require zero).
  uint64_t validationMessageCount() const { return validation_messages_.load(); }
  // Called by the debug messenger; public so the C callback can reach it.
  void recordValidationMessage() { validation_messages_.fetch_add(1); }

 private:
  Context() = default;
  void initDevice(uint32_t device_index, uint32_t instance_api_version);
  void finishInit();

  ContextOptions options_;
  bool owns_instance_ = false;
  bool owns_device_ = false;
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  VkQueue queue_ = VK_NULL_HANDLE;
  uint32_t queue_family_ = 0;
  DeviceDescription description_;
  std::unique_ptr<Allocator> allocator_;
  std::unique_ptr<PipelineCache> pipelines_;
  std::mutex queue_mutex_;
  std::atomic<uint64_t> validation_messages_{0};
  std::atomic<uint64_t> submits_{0};
};

}  // namespace lightloc::rt
