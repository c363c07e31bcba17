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

namespace lightloc::rt {

class Allocator;
class PipelineCache;

// Handles of a host application's Vulkan objects; the host keeps them alive for the Context's life.
// The device must have been created with Vulkan 1.1+ and a queue family supporting compute.
struct ExternalDevice {
  VkInstance instance = VK_NULL_HANDLE;
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  uint32_t queue_family = 0;
  uint32_t queue_index = 0;
};

// How to create a context; defaults come from the environment (runtime/env.h).
struct ContextOptions {
  std::string device;           // index or name substring; "" = best device
  bool validation = false;      // Khronos validation layer + debug messenger
  std::string pipeline_cache;   // directory of the on-disk pipeline cache; "" or "off" = none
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

  // The options the context was created with.
  const ContextOptions& options() const { return options_; }

  // Number of validation-layer warnings and errors seen so far (tests require zero).
  uint64_t validationMessageCount() const { return validation_messages_.load(); }
  // Called by the debug messenger; public so the C callback can reach it.
  void recordValidationMessage() { validation_messages_.fetch_add(1); }

 private:
  Context() = default;
  void initDevice(uint32_t device_index);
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
};

}  // namespace lightloc::rt
