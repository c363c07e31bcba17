// VkResult names and the errors they become.
#include "runtime/vk_check.h"

namespace lightloc::rt {

const char* vkResultName(VkResult result) {
  switch (result) {
#define LL_CASE(x) \
  case x: return #x;
    LL_CASE(VK_SUCCESS)
    LL_CASE(VK_NOT_READY)
    LL_CASE(VK_TIMEOUT)
    LL_CASE(VK_INCOMPLETE)
    LL_CASE(VK_ERROR_OUT_OF_HOST_MEMORY)
    LL_CASE(VK_ERROR_OUT_OF_DEVICE_MEMORY)
    LL_CASE(VK_ERROR_INITIALIZATION_FAILED)
    LL_CASE(VK_ERROR_DEVICE_LOST)
    LL_CASE(VK_ERROR_MEMORY_MAP_FAILED)
    LL_CASE(VK_ERROR_LAYER_NOT_PRESENT)
    LL_CASE(VK_ERROR_EXTENSION_NOT_PRESENT)
    LL_CASE(VK_ERROR_FEATURE_NOT_PRESENT)
    LL_CASE(VK_ERROR_INCOMPATIBLE_DRIVER)
    LL_CASE(VK_ERROR_TOO_MANY_OBJECTS)
    LL_CASE(VK_ERROR_FORMAT_NOT_SUPPORTED)
    LL_CASE(VK_ERROR_FRAGMENTED_POOL)
    LL_CASE(VK_ERROR_OUT_OF_POOL_MEMORY)
    LL_CASE(VK_ERROR_INVALID_EXTERNAL_HANDLE)
    LL_CASE(VK_ERROR_UNKNOWN)
#undef LL_CASE
    default: return "VK_ERROR_(unlisted)";
  }
}

void checkVk(VkResult result, const char* what) {
  if (result == VK_SUCCESS) return;
  std::string msg = std::string(what) + " failed: " + vkResultName(result);
  if (result == VK_ERROR_DEVICE_LOST) {
    msg += " (the GPU was lost: a shader took too long, or the driver reset the device; results are gone)";
  } else if (result == VK_ERROR_OUT_OF_DEVICE_MEMORY || result == VK_ERROR_OUT_OF_HOST_MEMORY) {
    msg += " (out of memory: reduce the batch size or the model width)";
  }
  throw DeviceError(msg);
}

}  // namespace lightloc::rt
