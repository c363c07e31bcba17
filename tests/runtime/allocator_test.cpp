// The sub-allocator: ranges never overlap, freed ranges are reused and coalesced.
#include "runtime/allocator.h"

#include "base/error.h"
#include "runtime/context.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

namespace lightloc::rt {
namespace {

using test::GpuTest;
class AllocatorTest : public GpuTest {};

TEST_F(AllocatorTest, RangesDoNotOverlapAndAreReused) {
  Allocator& alloc = context().allocator();
  VkMemoryRequirements req{};
  req.alignment = 64;
  req.memoryTypeBits = ~0u;
  const uint64_t base = alloc.bytesInUse();
  std::vector<Allocation> as;
  for (int i = 0; i < 50; ++i) {
    req.size = 1000 + 37 * i;
    std::string name = std::to_string(i);  // (not "t" + to_string: GCC 12 -Wrestrict false positive)
    as.push_back(alloc.allocate(req, MemoryUsage::Device, name));
  }
  for (size_t i = 0; i < as.size(); ++i) {
    EXPECT_EQ(as[i].offset % 256, 0u);
    for (size_t j = i + 1; j < as.size(); ++j) {
      if (as[i].memory != as[j].memory) continue;
      const bool disjoint = as[i].offset + as[i].size <= as[j].offset || as[j].offset + as[j].size <= as[i].offset;
      EXPECT_TRUE(disjoint) << i << " overlaps " << j;
    }
  }
  const VkDeviceSize first_offset = as[0].offset;
  VkDeviceMemory first_memory = as[0].memory;
  for (auto& a : as) alloc.release(a);
  EXPECT_EQ(alloc.bytesInUse(), base);
  req.size = 50 * 1000;  // fits only if the released ranges were coalesced again
  Allocation big = alloc.allocate(req, MemoryUsage::Device, "big");
  EXPECT_EQ(big.memory, first_memory);
  EXPECT_LE(big.offset, first_offset + 256);
  alloc.release(big);
}

TEST_F(AllocatorTest, LargeRequestsGetDedicatedMemory) {
  Allocator& alloc = context().allocator();
  VkMemoryRequirements req{};
  req.alignment = 256;
  req.memoryTypeBits = ~0u;
  req.size = 40ull << 20;
  Allocation a = alloc.allocate(req, MemoryUsage::Device, "dedicated");
  EXPECT_EQ(a.offset, 0u);
  // Device memory is mapped exactly where the device's memory is unified (lavapipe, integrated
  // GPUs); discrete GPUs get device-only memory and transfers go through staging.
  if (context().description().unified_memory) {
    EXPECT_NE(a.mapped, nullptr) << context().description().name;
  } else {
    EXPECT_EQ(a.mapped, nullptr) << context().description().name;
  }
  alloc.release(a);
}

// The VmFlags of the mapping of this process that contains `p` ("" when none does).
std::string mappingFlags(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto address = reinterpret_cast<std::uintptr_t>(p);
  bool inside = false;
  for (std::string line; std::getline(smaps, line);) {
    unsigned long long begin = 0, end = 0;
    if (std::sscanf(line.c_str(), "%llx-%llx ", &begin, &end) == 2 && line.find(' ') > line.find('-')) {
      inside = address >= begin && address < end;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      return line;
    }
  }
  return "";
}

bool kernelHasTransparentHugePages() { return std::ifstream("/sys/kernel/mm/transparent_hugepage/enabled").good(); }

// On lavapipe device memory is the process's own: a large block is advised huge before its first
// touch (VmFlags "hg"), and an allocator told not to leaves it alone.
TEST_F(AllocatorTest, AdvisesHugePagesForHostMemoryDevicesOnly) {
  VkMemoryRequirements req{};
  req.alignment = 256;
  req.memoryTypeBits = ~0u;
  req.size = 40ull << 20;
  const bool host_memory = context().description().type == "cpu";
  Allocator& shared = context().allocator();
  const uint64_t before = shared.bytesHugePageAdvised();
  Allocation a = shared.allocate(req, MemoryUsage::Device, "huge");
  if (host_memory && kernelHasTransparentHugePages()) {
    EXPECT_GE(shared.bytesHugePageAdvised() - before, 36ull << 20);
    // madvise splits the mapping: the advised interior starts at the first 2 MiB boundary.
    const char* inside = static_cast<const char*>(a.mapped) + (4 << 20);
    EXPECT_NE(mappingFlags(inside).find(" hg"), std::string::npos) << mappingFlags(inside);
  } else {
    EXPECT_EQ(shared.bytesHugePageAdvised(), before) << context().description().type;
  }
  shared.release(a);
  EXPECT_EQ(shared.bytesHugePageAdvised(), before);  // the dedicated block is gone

  Allocator plain(context().device(), context().physicalDevice(), context().description(), 0, false);
  Allocation b = plain.allocate(req, MemoryUsage::Device, "plain");
  EXPECT_EQ(plain.bytesHugePageAdvised(), 0u);
  if (b.mapped) {
    const char* inside = static_cast<const char*>(b.mapped) + (4 << 20);
    EXPECT_EQ(mappingFlags(inside).find(" hg"), std::string::npos) << mappingFlags(inside);
  }
  plain.release(b);
}

TEST_F(AllocatorTest, RefusesANewBlockBeyondMaxMemoryAllocationCountNamingTheTensor) {
  // An allocator of its own on the same device whose description allows two memory objects.
  DeviceDescription description = context().description();
  description.limits.max_memory_allocation_count = 2;
  Allocator alloc(context().device(), context().physicalDevice(), description);
  VkMemoryRequirements req{};
  req.alignment = 256;
  req.memoryTypeBits = ~0u;
  req.size = 40ull << 20;  // dedicated: one memory object each
  const Allocation a = alloc.allocate(req, MemoryUsage::Device, "first");
  const Allocation b = alloc.allocate(req, MemoryUsage::Device, "second");
  EXPECT_EQ(alloc.memoryObjects(), 2u);
  try {
    alloc.allocate(req, MemoryUsage::Device, "encoder.res3.weights");
    FAIL() << "a third memory object was allocated";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("'encoder.res3.weights'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("maxMemoryAllocationCount"), std::string::npos) << e.what();
  }
  alloc.release(a);  // a dedicated range frees its memory object: room again
  EXPECT_EQ(alloc.memoryObjects(), 1u);
  const Allocation c = alloc.allocate(req, MemoryUsage::Device, "third");
  alloc.release(b);
  alloc.release(c);
  EXPECT_EQ(alloc.memoryObjects(), 0u);
}

TEST_F(AllocatorTest, KeepsWithinTheMemoryLimitNamingTheTensor) {
  // An allocator of its own with a 100 MiB cap (LIGHTLOC_MEMORY_LIMIT_MIB=100).
  Allocator alloc(context().device(), context().physicalDevice(), context().description(), 100ull << 20);
  VkMemoryRequirements req{};
  req.alignment = 256;
  req.memoryTypeBits = ~0u;
  req.size = 40ull << 20;  // dedicated
  const Allocation a = alloc.allocate(req, MemoryUsage::Device, "first");
  const Allocation b = alloc.allocate(req, MemoryUsage::Device, "second");
  EXPECT_EQ(alloc.bytesAllocated(), 80ull << 20);
  try {
    alloc.allocate(req, MemoryUsage::Device, "encoder.res3.weights");
    FAIL() << "120 MiB were allocated under a 100 MiB limit";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("'encoder.res3.weights'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_MEMORY_LIMIT_MIB"), std::string::npos) << e.what();
  }
  EXPECT_EQ(alloc.bytesAllocated(), 80ull << 20);  // the refusal allocated nothing
  alloc.release(a);
  EXPECT_EQ(alloc.bytesAllocated(), 40ull << 20);
  const Allocation c = alloc.allocate(req, MemoryUsage::Device, "third");
  alloc.release(b);
  alloc.release(c);
  EXPECT_EQ(alloc.bytesAllocated(), 0u);
}

TEST_F(AllocatorTest, NearTheLimitASharedBlockShrinksToTheRequest) {
  // 70 MiB allowed: one 64 MiB shared block, then blocks just the size of each 1 MiB request.
  Allocator alloc(context().device(), context().physicalDevice(), context().description(), 70ull << 20);
  VkMemoryRequirements req{};
  req.alignment = 256;
  req.memoryTypeBits = ~0u;
  req.size = 1ull << 20;
  std::vector<Allocation> as;
  for (int i = 0; i < 70; ++i) as.push_back(alloc.allocate(req, MemoryUsage::Device, "row" + std::to_string(i)));
  EXPECT_EQ(alloc.bytesAllocated(), 70ull << 20);
  EXPECT_EQ(alloc.memoryObjects(), 7u);  // 64 MiB + six of 1 MiB
  EXPECT_THROW(alloc.allocate(req, MemoryUsage::Device, "row70"), DeviceError);
  // Per heap: everything in the one heap the device-memory type lives in.
  uint64_t per_heap = 0;
  for (uint64_t bytes : alloc.bytesAllocatedPerHeap()) per_heap += bytes;
  EXPECT_EQ(per_heap, 70ull << 20);
  for (const auto& a : as) alloc.release(a);
}

}  // namespace
}  // namespace lightloc::rt
