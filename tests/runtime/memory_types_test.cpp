// The memory-type choice per use on the memory layouts of devices not at hand (issue 20, item 6):
// discrete GPUs with and without ReBAR, an AMD APU with a small carve-out, a Mali-like GPU with
// cached and uncached types, a CPU device. Pure function of the properties: no device needed.
#include "runtime/memory_types.h"

#include <gtest/gtest.h>

#include <initializer_list>
#include <utility>

namespace lightloc::rt {
namespace {

constexpr VkDeviceSize kMiB = 1ull << 20;
constexpr VkMemoryPropertyFlags kLocal = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
constexpr VkMemoryPropertyFlags kHost = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
constexpr VkMemoryPropertyFlags kCached = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;

// Heaps (size, device-local?) and types (flags, heap), in the driver's order.
VkPhysicalDeviceMemoryProperties layout(std::initializer_list<std::pair<VkDeviceSize, bool>> heaps,
                                        std::initializer_list<std::pair<VkMemoryPropertyFlags, uint32_t>> types) {
  VkPhysicalDeviceMemoryProperties p{};
  for (const auto& [size, local] : heaps) {
    p.memoryHeaps[p.memoryHeapCount].size = size;
    p.memoryHeaps[p.memoryHeapCount++].flags = local ? VK_MEMORY_HEAP_DEVICE_LOCAL_BIT : 0;
  }
  for (const auto& [flags, heap] : types) {
    p.memoryTypes[p.memoryTypeCount].propertyFlags = flags;
    p.memoryTypes[p.memoryTypeCount++].heapIndex = heap;
  }
  return p;
}

TEST(MemoryTypes, ADiscreteGpuKeepsTensorsInVramAndOutOfTheBarHeap) {
  // NVIDIA without ReBAR: 24 GiB VRAM, 64 GiB system, a 256 MiB device-local host-visible BAR heap
  // listed before the VRAM type (as some drivers do).
  const auto p = layout({{24576 * kMiB, true}, {65536 * kMiB, false}, {256 * kMiB, true}},
                        {{kLocal | kHost, 2}, {kLocal, 0}, {kHost, 1}, {kHost | kCached, 1}});
  EXPECT_TRUE(isCarveOutHeap(p, 2, false));
  EXPECT_FALSE(isCarveOutHeap(p, 0, false));
  EXPECT_EQ(chooseMemoryType(p, ~0u, MemoryUsage::Device, false), 1u);
  EXPECT_EQ(chooseMemoryType(p, ~0u, MemoryUsage::Staging, false), 3u);  // cached for downloads
  // When the tensor's buffer allows the BAR type only, it still gets it rather than nothing.
  EXPECT_EQ(chooseMemoryType(p, 1u << 0, MemoryUsage::Device, false), 0u);
  EXPECT_EQ(chooseMemoryType(p, 1u << 2, MemoryUsage::Device, false), UINT32_MAX);
}

TEST(MemoryTypes, AnApuPutsTensorsInSystemMemoryRatherThanItsCarveOut) {
  // AMD APU (RADV): 512 MiB carve-out (device-local, also host-visible), 30 GiB GTT system memory.
  const auto p = layout({{512 * kMiB, true}, {30720 * kMiB, false}},
                        {{kLocal, 0}, {kHost, 1}, {kLocal | kHost, 0}, {kHost | kCached, 1}});
  EXPECT_TRUE(isCarveOutHeap(p, 0, true));
  EXPECT_FALSE(isCarveOutHeap(p, 0, false));  // it is the largest device-local heap
  EXPECT_EQ(chooseMemoryType(p, ~0u, MemoryUsage::Device, true), 3u);
  // Only the carve-out's types allowed: take them (the allocation may still fit).
  EXPECT_EQ(chooseMemoryType(p, (1u << 0) | (1u << 2), MemoryUsage::Device, true), 2u);
}

TEST(MemoryTypes, UnifiedMemoryPrefersTheCachedTypeForReadBacks) {
  // Mali-like: one heap, an uncached and a cached device-local host-visible type.
  const auto mali = layout({{8192 * kMiB, true}}, {{kLocal | kHost, 0}, {kLocal | kHost | kCached, 0}});
  EXPECT_EQ(chooseMemoryType(mali, ~0u, MemoryUsage::Device, true), 1u);
  EXPECT_EQ(chooseMemoryType(mali, 1u << 0, MemoryUsage::Device, true), 0u);
  // lavapipe: one heap, one type for everything.
  const auto cpu = layout({{24 * 1024 * kMiB, true}}, {{kLocal | kHost | kCached, 0}});
  EXPECT_EQ(chooseMemoryType(cpu, ~0u, MemoryUsage::Device, true), 0u);
  EXPECT_EQ(chooseMemoryType(cpu, ~0u, MemoryUsage::Staging, true), 0u);
  EXPECT_EQ(chooseMemoryType(cpu, 0u, MemoryUsage::Device, true), UINT32_MAX);
}

TEST(MemoryTypes, ReBarIsNotACarveOut) {
  // ReBAR: the whole 16 GiB of VRAM is host-visible; 32 GiB system memory.
  const auto p = layout({{16384 * kMiB, true}, {32768 * kMiB, false}}, {{kLocal | kHost, 0}, {kLocal, 0}, {kHost, 1}});
  EXPECT_FALSE(isCarveOutHeap(p, 0, false));
  EXPECT_EQ(chooseMemoryType(p, ~0u, MemoryUsage::Device, false), 0u);  // any device-local type of the VRAM
}

}  // namespace
}  // namespace lightloc::rt
