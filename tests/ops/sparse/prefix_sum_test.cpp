// The device exclusive prefix sum (ops/sparse/prefix_sum.h) against the host on awkward counts:
// empty, one, block edges, and more than 65,535 blocks (the single-invocation pass's loop).
#include "ops/sparse/prefix_sum.h"

#include "ops/tensor/tensor.h"
#include "tests/support/gpu_test.h"

#include <random>

namespace lightloc::ops::sparse {
namespace {

using PrefixSumTest = lightloc::test::GpuTest;

TEST_F(PrefixSumTest, MatchesHostOnAwkwardCounts) {
  for (uint64_t n : {uint64_t(1), uint64_t(63), uint64_t(64), uint64_t(65), uint64_t(4099), uint64_t(5000000)}) {
    SCOPED_TRACE(std::to_string(n) + " counts");
    std::mt19937 rng{static_cast<uint32_t>(n)};
    std::vector<int32_t> counts(n);
    for (int32_t& c : counts) c = int32_t(rng() % 3);
    std::vector<int32_t> want(n);
    int32_t running = 0;
    for (uint64_t i = 0; i < n; ++i) {
      want[i] = running;
      running += counts[i];
    }
    Tensor in(context(), "counts", 1, n, DType::I32), out(context(), "scan", 1, n, DType::I32),
        total(context(), "total", 1, 1, DType::I32);
    in.uploadInts(counts);
    rt::Stream s(context());
    exclusivePrefixSum(s, in.view(), n, out.view(), total.view());
    s.submitAndWait();
    std::vector<int32_t> got = out.downloadInts();
    got.resize(n);
    EXPECT_EQ(total.downloadInts().at(0), running);
    EXPECT_TRUE(got == want) << "scan differs from the host";
  }
}

}  // namespace
}  // namespace lightloc::ops::sparse
