// Memory-type choice per use (memory_types.h).
#include "runtime/memory_types.h"

#include <algorithm>
#include <vector>

namespace lightloc::rt {

bool isCarveOutHeap(const VkPhysicalDeviceMemoryProperties& props, uint32_t heap, bool of_all_heaps) {
  if (!(props.memoryHeaps[heap].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)) return false;
  VkDeviceSize largest = 0;
  for (uint32_t h = 0; h < props.memoryHeapCount; ++h) {
    if (of_all_heaps || (props.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT)) {
      largest = std::max(largest, props.memoryHeaps[h].size);
    }
  }
  return static_cast<double>(props.memoryHeaps[heap].size) < kCarveOutShare * static_cast<double>(largest);
}

uint32_t chooseMemoryType(const VkPhysicalDeviceMemoryProperties& props, uint32_t type_bits, MemoryUsage usage,
                          bool unified) {
  const VkMemoryPropertyFlags host = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  const VkMemoryPropertyFlags cached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
  const VkMemoryPropertyFlags local = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  enum class CarveOut { kAllowed, kOfVram, kOfAllHeaps };
  struct Wanted {
    VkMemoryPropertyFlags flags;
    CarveOut carve_out;
  };
  std::vector<Wanted> wanted;
  if (usage == MemoryUsage::Device && unified) {
    wanted = {{local | host | cached, CarveOut::kOfAllHeaps},
              {local | host, CarveOut::kOfAllHeaps},
              {host | cached, CarveOut::kOfAllHeaps},
              {local | host, CarveOut::kAllowed},  // a carve-out, still mapped
              {local, CarveOut::kAllowed}};
  } else if (usage == MemoryUsage::Device) {
    wanted = {{local, CarveOut::kOfVram}, {local, CarveOut::kAllowed}};
  } else {
    wanted = {{host | cached, CarveOut::kAllowed}, {host, CarveOut::kAllowed}};
  }
  for (const Wanted& w : wanted) {
    for (uint32_t t = 0; t < props.memoryTypeCount; ++t) {
      if (!(type_bits & (1u << t)) || (props.memoryTypes[t].propertyFlags & w.flags) != w.flags) continue;
      const uint32_t heap = props.memoryTypes[t].heapIndex;
      if (w.carve_out != CarveOut::kAllowed && isCarveOutHeap(props, heap, w.carve_out == CarveOut::kOfAllHeaps)) {
        continue;
      }
      return t;
    }
  }
  return UINT32_MAX;
}

}  // namespace lightloc::rt
