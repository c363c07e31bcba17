// The MPI job (run under mpirun -np 2 and 3): sums over ranks, the fixed-order chain equals one
// process's fold bit for bit whichever way the units are split, broadcasts, the host split.
#include "lightloc/parallel/communicator.h"
#include "lightloc/parallel/ordered_sum.h"
#include "lightloc/parallel/work_share.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>

namespace lightloc::parallel {
namespace {

TEST(MpiCommunicatorTest, SumsOverRanksAreTheSameOnEveryRank) {
  Communicator& comm = processCommunicator();
  ASSERT_GT(comm.size(), 1) << "run under mpirun -np 2 or more";
  EXPECT_TRUE(launchedByMpi());
  EXPECT_TRUE(parallelJobActive());
  EXPECT_NE(comm.transport().find("MPI"), std::string::npos) << comm.transport();
  const int n = comm.size(), r = comm.rank();
  std::vector<float> f{float(r + 1), 0.5f};
  std::vector<double> d{double(r) * 1e-3};
  std::vector<int64_t> i{int64_t{1} << 40, r};
  comm.allreduceSum(std::span<float>(f));
  comm.allreduceSum(std::span<double>(d));
  comm.allreduceSum(std::span<int64_t>(i));
  EXPECT_EQ(f[0], float(n * (n + 1) / 2));
  EXPECT_EQ(f[1], 0.5f * float(n));
  EXPECT_NEAR(d[0], 1e-3 * n * (n - 1) / 2, 1e-12);
  EXPECT_EQ(i[0], int64_t(n) << 40);
  EXPECT_EQ(i[1], n * (n - 1) / 2);
  EXPECT_EQ(comm.localSize(), n) << "one host";
  EXPECT_EQ(comm.localRank(), r);
  std::vector<char> text(6, '\0');
  if (r == n - 1) std::memcpy(text.data(), "ranks", 6);
  comm.broadcast(std::span<char>(text), n - 1);
  EXPECT_STREQ(text.data(), "ranks");
  comm.barrier();
}

TEST(MpiCommunicatorTest, TheChainFoldIsOneProcesssFoldBitForBit) {
  Communicator& comm = processCommunicator();
  const size_t elements = 1031, units = 7;
  // Every rank makes every unit (same seed); each adds only its own block.
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> value(-1.0f, 1.0f);
  std::vector<std::vector<float>> all(units, std::vector<float>(elements));
  std::vector<float> weights(units);
  for (size_t u = 0; u < units; ++u) {
    weights[u] = 0.1f + 0.3f * float(u);
    for (float& v : all[u]) v = value(rng) * (u % 2 ? 1e-5f : 1e3f);
  }
  std::vector<float> want(elements, 0.0f);
  for (size_t u = 0; u < units; ++u)
    for (size_t i = 0; i < elements; ++i) want[i] = want[i] + weights[u] * all[u][i];
  const Share share = shareOf(units, comm.rank(), comm.size());
  OrderedSum sum(elements);
  std::vector<float> mine;
  for (uint64_t u = share.begin; u < share.end; ++u) {
    sum.add(all[u]);
    mine.push_back(weights[u]);
  }
  const std::vector<float> got = sum.finish(comm, mine);
  EXPECT_EQ(0, std::memcmp(got.data(), want.data(), elements * 4)) << "rank " << comm.rank();
  // The plain allreduce of the ranks' partial sums is the tolerance case, not the bit-exact one.
  std::vector<float> partial(elements, 0.0f);
  for (uint64_t u = share.begin; u < share.end; ++u)
    for (size_t i = 0; i < elements; ++i) partial[i] = partial[i] + weights[u] * all[u][i];
  comm.allreduceSum(std::span<float>(partial));
  for (size_t i = 0; i < elements; ++i) ASSERT_NEAR(partial[i], want[i], 1e-3f * (1.0f + std::abs(want[i]))) << i;
}

}  // namespace
}  // namespace lightloc::parallel
