// How much memory LightLoc-VK may still take from a Vulkan heap before it allocates a block: the
// driver's budget where the device offers VK_EXT_memory_budget (it accounts for other processes and
// for the host renderer of an adopted device), else a share of the heap, and the user's own cap.
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::rt {

// `bytes` as whole MiB, rounded up ("129 MiB"), for messages.
std::string formatMiB(uint64_t bytes);

// Without VK_EXT_memory_budget the heap's size is all a device says; this share of it is shown as
// the budget (the Vulkan Memory Allocator's estimate), not enforced.
constexpr double kHeapShareWithoutBudget = 0.8;

// One heap's budget and use, in bytes.
struct HeapBudget {
  uint64_t budget = 0;       // what this process may use of the heap in all
  uint64_t usage = 0;        // what this process uses now (LightLoc-VK's own where the driver says nothing)
  bool from_driver = false;  // VK_EXT_memory_budget reported it
};

// The budget of every heap of `physical`. With `has_budget_extension` the driver's figures; else
// kHeapShareWithoutBudget of each heap's size with `own_usage[h]` (LightLoc-VK's bytes in heap h)
// as the usage.
std::vector<HeapBudget> queryHeapBudgets(VkPhysicalDevice physical, bool has_budget_extension,
                                         const std::vector<uint64_t>& own_usage);

// The budgets as a device without the extension has them: the share of each heap of `props`.
std::vector<HeapBudget> estimatedHeapBudgets(const VkPhysicalDeviceMemoryProperties& props,
                                             const std::vector<uint64_t>& own_usage);

// Why a new memory object of `bytes` in heap `heap` must not be allocated, or "" when it may:
// beyond the heap's budget where the driver reported it (an estimate is only shown), or beyond `limit` (the user's cap
// on LightLoc-VK's device memory, LIGHTLOC_MEMORY_LIMIT_MIB; 0 = none) given the `own_total` bytes LightLoc-VK holds.
// The reason names `tensor`, the heap and both figures.
std::string budgetRefusal(const HeapBudget& heap_budget, uint32_t heap, uint64_t bytes, uint64_t own_total,
                          uint64_t limit, const std::string& tensor);

}  // namespace lightloc::rt
