// Heap budgets from VK_EXT_memory_budget or estimated from the heap sizes, and the refusal text.
#include "runtime/memory_budget.h"

#include <algorithm>

namespace lightloc::rt {

namespace {
uint64_t ownIn(const std::vector<uint64_t>& own_usage, uint32_t heap) {
  return heap < own_usage.size() ? own_usage[heap] : 0;
}
}  // namespace

std::string formatMiB(uint64_t bytes) { return std::to_string((bytes + (1 << 20) - 1) >> 20) + " MiB"; }

std::vector<HeapBudget> estimatedHeapBudgets(const VkPhysicalDeviceMemoryProperties& props,
                                             const std::vector<uint64_t>& own_usage) {
  std::vector<HeapBudget> out(props.memoryHeapCount);
  for (uint32_t h = 0; h < props.memoryHeapCount; ++h) {
    out[h].budget = static_cast<uint64_t>(static_cast<double>(props.memoryHeaps[h].size) * kHeapShareWithoutBudget);
    out[h].usage = ownIn(own_usage, h);
  }
  return out;
}

std::vector<HeapBudget> queryHeapBudgets(VkPhysicalDevice physical, bool has_budget_extension,
                                         const std::vector<uint64_t>& own_usage) {
  VkPhysicalDeviceMemoryBudgetPropertiesEXT budget{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_BUDGET_PROPERTIES_EXT};
  VkPhysicalDeviceMemoryProperties2 props{VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MEMORY_PROPERTIES_2};
  if (has_budget_extension) props.pNext = &budget;
  vkGetPhysicalDeviceMemoryProperties2(physical, &props);
  if (!has_budget_extension) return estimatedHeapBudgets(props.memoryProperties, own_usage);
  std::vector<HeapBudget> out(props.memoryProperties.memoryHeapCount);
  for (uint32_t h = 0; h < out.size(); ++h) {
    out[h].budget = budget.heapBudget[h];
    // The driver's usage may lag our last allocation; never count less than what we hold.
    out[h].usage = std::max<uint64_t>(budget.heapUsage[h], ownIn(own_usage, h));
    out[h].from_driver = true;
  }
  return out;
}

std::string budgetRefusal(const HeapBudget& heap_budget, uint32_t heap, uint64_t bytes, uint64_t own_total,
                          uint64_t limit, const std::string& tensor) {
  if (limit && own_total + bytes > limit) {
    return "tensor '" + tensor + "' needs a new memory block of " + formatMiB(bytes) +
           ", but LightLoc-VK already holds " + formatMiB(own_total) + " of the " + formatMiB(limit) +
           " LIGHTLOC_MEMORY_LIMIT_MIB allows: raise the limit, or reduce the batch size or the model width";
  }
  // An estimate is not enforced: lavapipe reports a 2 GiB heap and allocates far past it, and a
  // real heap that is full fails vkAllocateMemory, which the allocator reports by name anyway.
  if (heap_budget.from_driver && heap_budget.usage + bytes > heap_budget.budget) {
    const std::string source = "the driver's budget (VK_EXT_memory_budget)";
    return "tensor '" + tensor + "' needs a new memory block of " + formatMiB(bytes) + " in memory heap " +
           std::to_string(heap) + ", where " + formatMiB(heap_budget.usage) + " of " + formatMiB(heap_budget.budget) +
           " allowed by " + source +
           " is in use: reduce the batch size or the model width, or free memory other "
           "programs hold on this device";
  }
  return "";
}

}  // namespace lightloc::rt
