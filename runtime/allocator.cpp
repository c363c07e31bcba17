// Block sub-allocation with first-fit and coalescing free lists.
#include "runtime/allocator.h"

#include "base/error.h"
#include "runtime/host_pages.h"
#include "runtime/memory_budget.h"
#include "runtime/vk_check.h"

#include <algorithm>
#include <numeric>
#include <optional>

namespace lightloc::rt {

namespace {
constexpr VkDeviceSize kBlockSize = 64ull << 20;           // shared blocks
constexpr VkDeviceSize kDedicatedThreshold = 32ull << 20;  // larger requests get their own memory
constexpr VkDeviceSize kMinAlignment = 256;

VkDeviceSize alignUp(VkDeviceSize v, VkDeviceSize a) { return (v + a - 1) / a * a; }

}  // namespace

Allocator::Allocator(VkDevice device, VkPhysicalDevice physical, const DeviceDescription& description,
                     uint64_t memory_limit, bool huge_pages)
    : device_(device),
      physical_(physical),
      memory_limit_(memory_limit),
      description_(description),
      huge_pages_(huge_pages) {
  vkGetPhysicalDeviceMemoryProperties(physical, &props_);
  heap_bytes_.assign(props_.memoryHeapCount, 0);
  device_mapped_ = description.unified_memory;
}

Allocator::~Allocator() {
  for (auto& b : blocks_) {
    if (b.memory == VK_NULL_HANDLE) continue;
    if (b.mapped) vkUnmapMemory(device_, b.memory);
    vkFreeMemory(device_, b.memory, nullptr);
  }
}

uint32_t Allocator::chooseType(uint32_t type_bits, MemoryUsage usage) const {
  const uint32_t type = chooseMemoryType(props_, type_bits, usage, device_mapped_);
  if (type == UINT32_MAX) {
    throw DeviceError("no suitable Vulkan memory type for " +
                      std::string(usage == MemoryUsage::Device ? "device" : "staging") + " memory");
  }
  return type;
}

std::string Allocator::refusal(VkDeviceSize size, uint32_t type, const std::string& name) const {
  const uint32_t heap = props_.memoryTypes[type].heapIndex;
  const std::vector<HeapBudget> budgets = queryHeapBudgets(physical_, description_.has_ext_memory_budget, heap_bytes_);
  return budgetRefusal(budgets[heap], heap, size, allocatedLocked(), memory_limit_, name);
}

int Allocator::newBlock(VkDeviceSize size, uint32_t type, bool dedicated, const std::string& name) {
  VkMemoryAllocateInfo info{VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO};
  info.allocationSize = size;
  info.memoryTypeIndex = type;
  if (memory_objects_ >= description_.limits.max_memory_allocation_count) {
    throw DeviceError("tensor '" + name + "' needs a new memory block of " + formatMiB(size) +
                      ", but the device allows " + std::to_string(description_.limits.max_memory_allocation_count) +
                      " memory allocations (maxMemoryAllocationCount) and all are in use (" + formatMiB(in_use_) +
                      " handed out)");
  }
  if (const std::string why = refusal(size, type, name); !why.empty()) throw DeviceError(why);
  Block b;
  VkResult r = vkAllocateMemory(device_, &info, nullptr, &b.memory);
  if (r == VK_ERROR_OUT_OF_DEVICE_MEMORY || r == VK_ERROR_OUT_OF_HOST_MEMORY) {
    throw DeviceError("out of device memory allocating " + formatMiB(size) + " for tensor '" + name + "' (" +
                      formatMiB(in_use_) + " already in use): reduce the batch size or the model width");
  }
  checkVk(r, ("vkAllocateMemory for tensor '" + name + "'").c_str());
  if (props_.memoryTypes[type].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT) {
    LL_VK_CHECK(vkMapMemory(device_, b.memory, 0, VK_WHOLE_SIZE, 0, &b.mapped));
    // Before the first touch, so that the pages are faulted in huge (measured: README, Session 16).
    if (huge_pages_) {
      b.huge_page_bytes = adviseHugePages(b.mapped, size);
      huge_page_bytes_ += b.huge_page_bytes;
    }
  }
  b.size = size;
  b.type = type;
  b.dedicated = dedicated;
  b.free[0] = size;
  ++memory_objects_;
  heap_bytes_[props_.memoryTypes[type].heapIndex] += size;
  blocks_.push_back(std::move(b));
  return static_cast<int>(blocks_.size() - 1);
}

Allocation Allocator::allocate(const VkMemoryRequirements& req, MemoryUsage usage, const std::string& name) {
  if (req.size > description_.limits.max_memory_allocation) {
    throw DeviceError("tensor '" + name + "' needs " + formatMiB(req.size) +
                      ", more than the device's largest allocation (" +
                      formatMiB(description_.limits.max_memory_allocation) + ")");
  }
  std::lock_guard<std::mutex> lock(mutex_);
  const uint32_t type = chooseType(req.memoryTypeBits, usage);
  const VkDeviceSize align = std::max<VkDeviceSize>(req.alignment, kMinAlignment);
  const VkDeviceSize size = alignUp(std::max<VkDeviceSize>(req.size, 1), align);

  auto take = [&](int bi) -> std::optional<Allocation> {
    Block& b = blocks_[bi];
    for (auto it = b.free.begin(); it != b.free.end(); ++it) {
      VkDeviceSize start = alignUp(it->first, align);
      VkDeviceSize end = it->first + it->second;
      if (start + size > end) continue;
      VkDeviceSize head = start - it->first, tail = end - (start + size);
      VkDeviceSize region = it->first;
      b.free.erase(it);
      if (head) b.free[region] = head;
      if (tail) b.free[start + size] = tail;
      Allocation a;
      a.memory = b.memory;
      a.offset = start;
      a.size = size;
      a.mapped = b.mapped ? static_cast<char*>(b.mapped) + start : nullptr;
      a.block = bi;
      in_use_ += size;
      return a;
    }
    return std::nullopt;
  };

  if (size <= kDedicatedThreshold) {
    for (int bi = 0; bi < static_cast<int>(blocks_.size()); ++bi) {
      if (blocks_[bi].memory != VK_NULL_HANDLE && !blocks_[bi].dedicated && blocks_[bi].type == type) {
        if (auto a = take(bi)) return *a;
      }
    }
    VkDeviceSize block = std::min(kBlockSize, description_.limits.max_memory_allocation);
    // Near the budget a block just large enough is better than a refusal.
    if (block > size && !refusal(block, type, name).empty()) block = size;
    int bi = newBlock(block, type, false, name);
    return *take(bi);
  }
  int bi = newBlock(size, type, true, name);
  return *take(bi);
}

void Allocator::release(const Allocation& a) {
  if (a.block < 0) return;
  std::lock_guard<std::mutex> lock(mutex_);
  Block& b = blocks_[a.block];
  in_use_ -= a.size;
  if (b.dedicated) {
    if (b.mapped) vkUnmapMemory(device_, b.memory);
    vkFreeMemory(device_, b.memory, nullptr);
    heap_bytes_[props_.memoryTypes[b.type].heapIndex] -= b.size;
    huge_page_bytes_ -= b.huge_page_bytes;
    b = Block{};
    --memory_objects_;
    return;
  }
  auto [it, inserted] = b.free.emplace(a.offset, a.size);
  (void)inserted;
  auto next = std::next(it);
  if (next != b.free.end() && it->first + it->second == next->first) {
    it->second += next->second;
    b.free.erase(next);
  }
  if (it != b.free.begin()) {
    auto prev = std::prev(it);
    if (prev->first + prev->second == it->first) {
      prev->second += it->second;
      b.free.erase(it);
    }
  }
}

uint64_t Allocator::bytesInUse() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return in_use_;
}

uint64_t Allocator::bytesAllocated() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return allocatedLocked();
}

uint64_t Allocator::allocatedLocked() const {
  return std::accumulate(heap_bytes_.begin(), heap_bytes_.end(), uint64_t{0});
}

std::vector<uint64_t> Allocator::bytesAllocatedPerHeap() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return heap_bytes_;
}

uint64_t Allocator::bytesHugePageAdvised() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return huge_page_bytes_;
}

uint32_t Allocator::memoryObjects() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return memory_objects_;
}

}  // namespace lightloc::rt
