// A Vulkan instance and device made the way a host renderer makes its own (no LightLoc-VK code),
// for the Context::adopt tests: the validation layer is on when LIGHTLOC_VALIDATION=1 and every
// message it reports is counted, so a test can require silence.
#pragma once

#include "runtime/context.h"

#include <vulkan/vulkan.h>

#include <atomic>
#include <cstdint>

namespace lightloc::test {

class HostDevice {
 public:
  // Creates an instance at `api_version` and a device on lavapipe (else device 0) with one
  // compute queue and exactly the features and extensions `enable` names (api_version is taken
  // from the instance).
  HostDevice(uint32_t api_version, const rt::HostEnabledFeatures& enable);
  ~HostDevice();
  HostDevice(const HostDevice&) = delete;
  HostDevice& operator=(const HostDevice&) = delete;

  // The handles and the declaration to pass to Context::adopt.
  rt::ExternalDevice external() const;
  VkPhysicalDevice physical() const { return physical_; }
  VkDevice device() const { return device_; }
  // Validation messages seen so far (0 when validation is off).
  uint64_t validationMessages() const { return messages_.load(); }
  // Called by the debug messenger.
  void countMessage() { messages_.fetch_add(1); }

 private:
  VkInstance instance_ = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
  VkPhysicalDevice physical_ = VK_NULL_HANDLE;
  VkDevice device_ = VK_NULL_HANDLE;
  uint32_t family_ = 0;
  rt::HostEnabledFeatures enabled_;
  std::atomic<uint64_t> messages_{0};
};

}  // namespace lightloc::test
