// Heap budgets and the refusal before a block is allocated (issue 20, item 6), on figures of
// devices not at hand: a driver budget that other processes' use has shrunk, a device without
// VK_EXT_memory_budget, and the user's LIGHTLOC_MEMORY_LIMIT_MIB. Pure functions: no device.
#include "runtime/memory_budget.h"

#include <gtest/gtest.h>

namespace lightloc::rt {
namespace {

constexpr uint64_t kMebibyte = 1ull << 20;

TEST(MemoryBudget, WithoutTheExtensionEachHeapIsBudgetedAtItsShare) {
  VkPhysicalDeviceMemoryProperties p{};
  p.memoryHeapCount = 2;
  p.memoryHeaps[0].size = 1000 * kMebibyte;
  p.memoryHeaps[1].size = 64 * kMebibyte;
  const std::vector<HeapBudget> b = estimatedHeapBudgets(p, {300 * kMebibyte});
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b[0].budget, static_cast<uint64_t>(1000 * kMebibyte * kHeapShareWithoutBudget));
  EXPECT_EQ(b[0].usage, 300 * kMebibyte);  // our own bytes: nobody else's are known
  EXPECT_EQ(b[1].usage, 0u);               // own_usage shorter than the heap list
  EXPECT_FALSE(b[0].from_driver);
}

TEST(MemoryBudget, AFittingBlockIsAllowed) {
  const HeapBudget heap{1000 * kMebibyte, 900 * kMebibyte, true};
  EXPECT_EQ(budgetRefusal(heap, 0, 100 * kMebibyte, 0, 0, "t"), "");
}

TEST(MemoryBudget, TheDriversBudgetRefusesNamingTensorHeapAndFigures) {
  // A renderer beside us holds most of the VRAM: the driver's usage counts it.
  const HeapBudget heap{8192 * kMebibyte, 8000 * kMebibyte, true};
  const std::string why = budgetRefusal(heap, 1, 256 * kMebibyte, 100 * kMebibyte, 0, "encoder.res3.weights");
  ASSERT_FALSE(why.empty());
  EXPECT_NE(why.find("'encoder.res3.weights'"), std::string::npos) << why;
  EXPECT_NE(why.find("memory heap 1"), std::string::npos) << why;
  EXPECT_NE(why.find("8000 MiB of 8192 MiB"), std::string::npos) << why;
  EXPECT_NE(why.find("VK_EXT_memory_budget"), std::string::npos) << why;
}

TEST(MemoryBudget, AnEstimatedBudgetIsNotEnforced) {
  // lavapipe: a 2 GiB heap it allocates far beyond; only a driver's figure refuses.
  const HeapBudget estimated{1639 * kMebibyte, 1600 * kMebibyte, false};
  EXPECT_EQ(budgetRefusal(estimated, 0, 64 * kMebibyte, 1600 * kMebibyte, 0, "scr.hidden"), "");
  const HeapBudget reported{1639 * kMebibyte, 1600 * kMebibyte, true};
  EXPECT_NE(budgetRefusal(reported, 0, 64 * kMebibyte, 1600 * kMebibyte, 0, "scr.hidden"), "");
}

TEST(MemoryBudget, TheUsersLimitRefusesBeforeTheHeapIsFull) {
  const HeapBudget heap{100000 * kMebibyte, 0, true};
  EXPECT_EQ(budgetRefusal(heap, 0, 64 * kMebibyte, 192 * kMebibyte, 256 * kMebibyte, "a"), "");  // exactly at the limit
  const std::string why = budgetRefusal(heap, 0, 64 * kMebibyte, 193 * kMebibyte, 256 * kMebibyte, "frame.features");
  EXPECT_NE(why.find("LIGHTLOC_MEMORY_LIMIT_MIB"), std::string::npos) << why;
  EXPECT_NE(why.find("'frame.features'"), std::string::npos) << why;
  EXPECT_NE(why.find("256 MiB"), std::string::npos) << why;
}

}  // namespace
}  // namespace lightloc::rt
