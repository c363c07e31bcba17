// The single-process job and the pieces every rank computes alone: the split of a step's units,
// the fixed-order fold, the device each rank drives.
#include "lightloc/parallel/communicator.h"
#include "lightloc/parallel/ordered_sum.h"
#include "lightloc/parallel/rank_device.h"
#include "lightloc/parallel/work_share.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

namespace lightloc::parallel {
namespace {

TEST(WorkShareTest, BlocksAreContiguousBalancedAndCoverEveryUnit) {
  for (uint64_t units : {0u, 1u, 2u, 5u, 9u, 64u, 1001u}) {
    for (int size : {1, 2, 3, 7, 16}) {
      uint64_t next = 0, smallest = ~uint64_t{0}, largest = 0;
      for (int r = 0; r < size; ++r) {
        const Share s = shareOf(units, r, size);
        EXPECT_EQ(s.begin, next) << units << " units, rank " << r << " of " << size;
        next = s.end;
        smallest = std::min(smallest, s.size());
        largest = std::max(largest, s.size());
      }
      EXPECT_EQ(next, units) << "every unit once";
      EXPECT_LE(largest - smallest, 1u) << units << " over " << size;
    }
  }
  EXPECT_TRUE(shareOf(9, 1, 2).contains(5));
  EXPECT_FALSE(shareOf(9, 1, 2).contains(4)) << "rank 0 takes the extra unit";
}

TEST(LocalCommunicatorTest, IsAJobOfOneWhoseCollectivesKeepTheValues) {
  auto comm = makeLocalCommunicator();
  EXPECT_EQ(comm->rank(), 0);
  EXPECT_EQ(comm->size(), 1);
  EXPECT_TRUE(comm->isRoot());
  std::vector<float> f{1.5f, -2.0f};
  std::vector<int64_t> i{7};
  comm->allreduceSum(std::span<float>(f));
  comm->allreduceSum(std::span<int64_t>(i));
  comm->broadcast(std::span<float>(f), 0);
  EXPECT_EQ(f, (std::vector<float>{1.5f, -2.0f}));
  EXPECT_EQ(i[0], 7);
  EXPECT_THROW(comm->send(std::span<const float>(f), 1), Error);
  EXPECT_FALSE(launchedByMpi()) << "ctest starts this test without mpirun";
  EXPECT_EQ(processCommunicator().size(), 1);
  EXPECT_FALSE(parallelJobActive());
}

TEST(OrderedSumTest, OneProcessFoldsTheUnitsLeftToRightWithTheirWeights) {
  auto comm = makeLocalCommunicator();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> value(-1e3f, 1e3f);
  const size_t n = 257;
  std::vector<std::vector<float>> units(5, std::vector<float>(n));
  for (auto& u : units)
    for (float& v : u) v = value(rng) * (rng() % 2 ? 1e-6f : 1.0f);  // mixed magnitudes: order matters
  const std::vector<float> weights{0.25f, 1.0f, 0.5f, 3.0f, 0.125f};
  OrderedSum sum(n);
  for (const auto& u : units) sum.add(u);
  EXPECT_EQ(sum.units(), 5u);
  const std::vector<float> got = sum.finish(*comm, weights);
  std::vector<float> want(n, 0.0f);
  for (size_t u = 0; u < units.size(); ++u)
    for (size_t i = 0; i < n; ++i) want[i] = want[i] + weights[u] * units[u][i];
  ASSERT_EQ(0, std::memcmp(got.data(), want.data(), n * 4));
  EXPECT_EQ(sum.units(), 0u) << "finish clears";
  std::vector<float> reversed(n, 0.0f);
  for (size_t u = units.size(); u-- > 0;)
    for (size_t i = 0; i < n; ++i) reversed[i] = reversed[i] + weights[u] * units[u][i];
  EXPECT_NE(0, std::memcmp(got.data(), reversed.data(), n * 4)) << "the data must be order-sensitive for this test";
  EXPECT_THROW(sum.add(std::vector<float>(n + 1)), Error);
  sum.add(units[0]);
  EXPECT_THROW(sum.finish(*comm, weights), Error) << "5 weights for 1 unit";
}

TEST(RankDeviceTest, ListsCycleOverLocalRanksAndOneValueIsEveryRanks) {
  const std::vector<uint32_t> none;
  EXPECT_EQ(rankDeviceSelector("0,1", 0, 4, none), "0");
  EXPECT_EQ(rankDeviceSelector("0,1", 1, 4, none), "1");
  EXPECT_EQ(rankDeviceSelector("0,1", 3, 4, none), "1");
  EXPECT_EQ(rankDeviceSelector("nvidia,amd,", 2, 3, none), "nvidia") << "an empty entry is ignored";
  EXPECT_EQ(rankDeviceSelector("llvmpipe", 5, 8, none), "llvmpipe");
  EXPECT_EQ(rankDeviceSelector("", 0, 1, none), "") << "one rank, nothing asked: the best device";
  // Unset with several ranks: round-robin over the usable devices (indices 1, 2 and 4 of the host).
  const std::vector<uint32_t> usable{1, 2, 4};
  EXPECT_EQ(rankDeviceSelector("", 0, 4, usable), "1");
  EXPECT_EQ(rankDeviceSelector("", 2, 4, usable), "4");
  EXPECT_EQ(rankDeviceSelector("", 3, 4, usable), "1");
  EXPECT_EQ(rankDeviceSelector("", 1, 2, none), "") << "none usable: device choice names what is missing";
  EXPECT_TRUE(usableDevices({rt::DeviceDescription{}}).empty()) << "a device without any feature";
}

}  // namespace
}  // namespace lightloc::parallel
