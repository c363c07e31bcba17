// Device-memory sub-allocator: few large VkDeviceMemory blocks carved into aligned ranges, so that
// thousands of tensors do not each cost a vkAllocateMemory (slow, and capped by maxMemoryAllocationCount).
#pragma once

#include "runtime/device_info.h"
#include "runtime/memory_types.h"

#include <vulkan/vulkan.h>

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace lightloc::rt {

// One range handed out by the Allocator; the Allocator owns the memory.
struct Allocation {
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;
  VkDeviceSize size = 0;
  void* mapped = nullptr;  // host pointer to offset, or nullptr when not host-visible
  int block = -1;          // index of the block, -1 for none
};

class Allocator {
 public:
  // Creates an allocator for `device`; it never outlives the device. `memory_limit` caps the bytes
  // of memory objects it allocates (0 = none); each heap's budget (runtime/memory_budget.h) applies too.
  // `huge_pages`: advise transparent huge pages on mapped blocks (host-memory devices only).
  Allocator(VkDevice device, VkPhysicalDevice physical, const DeviceDescription& description, uint64_t memory_limit = 0,
            bool huge_pages = false);
  ~Allocator();
  Allocator(const Allocator&) = delete;
  Allocator& operator=(const Allocator&) = delete;

  // Returns a range satisfying `req`; `name` (the tensor's) appears in any error.
  Allocation allocate(const VkMemoryRequirements& req, MemoryUsage usage, const std::string& name);
  // Returns a range to its block (blocks themselves are kept for reuse until destruction).
  void release(const Allocation& allocation);

  // True when MemoryUsage::Device memory is host-visible and mapped (no staging needed).
  bool deviceMemoryIsMapped() const { return device_mapped_; }
  // Bytes currently handed out.
  uint64_t bytesInUse() const;
  // VkDeviceMemory objects currently allocated (blocks and dedicated ranges), which the device
  // caps at maxMemoryAllocationCount.
  uint32_t memoryObjects() const;
  // Bytes of memory objects allocated (blocks, free ranges included), in all and per heap.
  uint64_t bytesAllocated() const;
  std::vector<uint64_t> bytesAllocatedPerHeap() const;
  // Bytes of mapped blocks the kernel accepted the huge-page advice for.
  uint64_t bytesHugePageAdvised() const;

 private:
  struct Block {
    VkDeviceMemory memory = VK_NULL_HANDLE;
    VkDeviceSize size = 0;
    uint32_t type = 0;
    void* mapped = nullptr;
    bool dedicated = false;
    uint64_t huge_page_bytes = 0;               // of this block, advised huge
    std::map<VkDeviceSize, VkDeviceSize> free;  // offset -> size, coalesced
  };
  uint32_t chooseType(uint32_t type_bits, MemoryUsage usage) const;
  int newBlock(VkDeviceSize size, uint32_t type, bool dedicated, const std::string& name);
  // "" when a memory object of `size` in memory type `type` keeps within the budget and the limit.
  std::string refusal(VkDeviceSize size, uint32_t type, const std::string& name) const;

  VkDevice device_;
  VkPhysicalDevice physical_;
  uint64_t memory_limit_ = 0;
  std::vector<uint64_t> heap_bytes_;  // bytes of memory objects per heap (their sum: bytesAllocated)
  // The sum of heap_bytes_ (the caller holds mutex_).
  uint64_t allocatedLocked() const;
  VkPhysicalDeviceMemoryProperties props_{};
  DeviceDescription description_;
  bool device_mapped_ = false;
  std::vector<Block> blocks_;
  mutable std::mutex mutex_;
  uint64_t in_use_ = 0;
  uint32_t memory_objects_ = 0;
  bool huge_pages_ = false;
  uint64_t huge_page_bytes_ = 0;
};

}  // namespace lightloc::rt
