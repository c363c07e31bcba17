// Checking of every VkResult: failures become lightloc::DeviceError with the call and the result.
#pragma once

#include "base/error.h"

#include <vulkan/vulkan.h>

#include <string>

namespace lightloc::rt {

// Readable name of a VkResult ("VK_ERROR_DEVICE_LOST").
const char* vkResultName(VkResult result);

// Throws DeviceError describing `what` when result is not VK_SUCCESS; device loss and
// out-of-memory get their own explanations.
void checkVk(VkResult result, const char* what);

}  // namespace lightloc::rt

// Checks a Vulkan call; the message names the call.
#define LL_VK_CHECK(call) ::lightloc::rt::checkVk((call), #call)
