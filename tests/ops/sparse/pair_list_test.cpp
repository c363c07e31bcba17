// The pair list of a kernel map (ops/sparse/pair_list.h) against its host reference on awkward
// tables (empty, one row, one offset, odd sizes, more than 65,535 workgroups), bit-identical
// reruns, and the weight gradient over it against the CPU reference, whole and chunked.
#include "ops/sparse/pair_list.h"

#include "base/error.h"
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_reference.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <random>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;

// A rows x volume table whose entries are input rows in [0, in_rows) with probability `fill`, else -1.
std::vector<int32_t> randomTable(uint64_t rows, uint32_t volume, uint64_t in_rows, double fill, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<int32_t> t(rows * volume);
  for (int32_t& v : t) v = u(rng) < fill ? int32_t(rng() % std::max<uint64_t>(in_rows, 1)) : -1;
  return t;
}

class PairListTest : public GpuTest {
 protected:
  Tensor upload(const std::vector<int32_t>& table, uint64_t rows, uint32_t volume) {
    Tensor t(context(), "nbr", rows, volume, DType::I32);
    if (rows) t.uploadInts(table);
    return t;
  }

  // The device list: its first offsets[volume] pairs and the offsets.
  std::vector<int32_t> build(const Tensor& nbr, std::vector<int32_t>* offsets) {
    rt::Stream s(context());
    PairList list = recordPairList(s, nbr, "test map");
    s.submitAndWait();
    EXPECT_TRUE(list.defined());
    *offsets = list.offsets.downloadInts();
    std::vector<int32_t> pairs = list.pairs.downloadInts();
    pairs.resize(2 * uint64_t(offsets->back()));
    return pairs;
  }
};

TEST_F(PairListTest, MatchesReferenceOnAwkwardTables) {
  struct Case {
    uint64_t rows;
    uint32_t volume;
    double fill;
  };
  for (const Case& c : {Case{0, 27, 0.5}, Case{1, 27, 0.5}, Case{1, 1, 1.0}, Case{37, 27, 0.4}, Case{513, 8, 0.0},
                        Case{1000, 27, 1.0}, Case{333, 27, 0.1}}) {
    SCOPED_TRACE(std::to_string(c.rows) + " rows x " + std::to_string(c.volume) + ", fill " + std::to_string(c.fill));
    const auto table = randomTable(c.rows, c.volume, 50, c.fill, c.rows + c.volume);
    std::vector<int32_t> want_offsets, got_offsets;
    const auto want = referencePairList(table, c.rows, c.volume, &want_offsets);
    const auto got = build(upload(table, c.rows, c.volume), &got_offsets);
    EXPECT_EQ(got_offsets, want_offsets);
    EXPECT_EQ(got, want);
  }
}

TEST_F(PairListTest, LargeTableOverManyWorkgroupsAndRerunsBitIdentical) {
  const uint64_t rows = 160000;  // 4.32 M entries: 67,500 workgroups of 64
  const uint32_t volume = 27;
  const auto table = randomTable(rows, volume, rows, 0.4, 3);
  std::vector<int32_t> want_offsets, first_offsets, again_offsets;
  const auto want = referencePairList(table, rows, volume, &want_offsets);
  const Tensor nbr = upload(table, rows, volume);
  const auto first = build(nbr, &first_offsets);
  EXPECT_EQ(first_offsets, want_offsets);
  EXPECT_TRUE(first == want) << "pair list differs from the reference";
  const auto again = build(nbr, &again_offsets);
  EXPECT_TRUE(again == first && again_offsets == first_offsets) << "a rerun differs";
}

TEST_F(PairListTest, WeightGradientOverPairsMatchesReference) {
  const uint64_t in_rows = 3001, out_rows = 2003;
  const uint32_t volume = 27;
  for (uint32_t cin : {5u, 64u}) {  // 5 -> 7 and 64 -> 32
    const uint32_t cout = cin == 5 ? 7 : 32;
    SCOPED_TRACE(std::to_string(cin) + " -> " + std::to_string(cout));
    const auto table = randomTable(out_rows, volume, in_rows, 0.35, cin);
    const auto x = randomFloats(in_rows * cin, 1), dy = randomFloats(out_rows * cout, 2);
    const auto w = randomFloats(uint64_t(volume) * cin * cout, 3);
    std::vector<float> gx, want;
    convBackwardReference(table, volume, x, in_rows, cin, w, cout, dy, gx, want);
    Tensor nbr = upload(table, out_rows, volume);
    Tensor in = Tensor::fromHost(context(), "x", in_rows, cin, x);
    Tensor grad_out = Tensor::fromHost(context(), "dY", out_rows, cout, dy);
    rt::Stream s(context());
    PairList list = recordPairList(s, nbr, "test map");
    Tensor g_whole(context(), "dW", uint64_t(volume) * cin, cout), g_split(context(), "dW split", volume * cin, cout),
        g_chunked(context(), "dW chunked", volume * cin, cout), g_map(context(), "dW map", volume * cin, cout);
    SparseConvOptions whole, split, chunked;
    split.wgrad_splits = 3;
    split.wgrad_channels = 4;
    // Windows of the input and of dY (several of each), bindings just large enough for dW; the
    // pair list is bound whole whatever the option (only the device's limit applies to it).
    chunked.max_binding_bytes = g_chunked.bytes();
    implicitGemmWeightGradient(s, list, in, grad_out, g_whole, whole);
    implicitGemmWeightGradient(s, list, in, grad_out, g_split, split);
    implicitGemmWeightGradient(s, list, in, grad_out, g_chunked, chunked);
    implicitGemmWeightGradient(s, nbr, in, grad_out, g_map, whole);
    s.submitAndWait();
    ASSERT_GT(in.bytes(), 2 * chunked.max_binding_bytes) << "the case must need several input windows";
    ASSERT_GT(grad_out.bytes(), chunked.max_binding_bytes) << "the case must need dY windows";
    lightloc::test::expectClose(g_whole.download(), want, 1e-4, 1e-4, "pair list");
    lightloc::test::expectClose(g_split.download(), want, 1e-4, 1e-4, "pair list, 3 splits, 4 channels a tile");
    lightloc::test::expectClose(g_chunked.download(), want, 1e-4, 1e-4, "pair list, windows");
    lightloc::test::expectClose(g_map.download(), want, 1e-4, 1e-4, "map rows");
  }
}

// 600,000 pairs of one offset are 75,000 rounds of 8: more than lavapipe runs in one invocation
// (65,535 loop iterations, silently), so the launcher must split them even when asked for one.
TEST_F(PairListTest, LongListsSplitUnderTheLoopLimit) {
  const uint64_t rows = 600000;
  std::vector<int32_t> table(rows);
  for (uint64_t o = 0; o < rows; ++o) table[o] = int32_t((o * 7) % rows);
  const auto x = randomFloats(rows * 4, 5), dy = randomFloats(rows * 4, 6), w = randomFloats(16, 7);
  std::vector<float> gx, want;
  convBackwardReference(table, 1, x, rows, 4, w, 4, dy, gx, want);
  Tensor nbr = upload(table, rows, 1);
  Tensor in = Tensor::fromHost(context(), "x", rows, 4, x);
  Tensor grad_out = Tensor::fromHost(context(), "dY", rows, 4, dy);
  Tensor g_list(context(), "dW list", 4, 4), g_map(context(), "dW map", 4, 4);
  SparseConvOptions one;
  one.wgrad_splits = 1;
  rt::Stream s(context());
  PairList list = recordPairList(s, nbr, "long map");
  implicitGemmWeightGradient(s, list, in, grad_out, g_list, one);
  implicitGemmWeightGradient(s, nbr, in, grad_out, g_map, one);
  s.submitAndWait();
  lightloc::test::expectClose(g_list.download(), want, 1e-4, 1e-4, "pair list");
  lightloc::test::expectClose(g_map.download(), want, 1e-4, 1e-4, "map rows");
}

TEST_F(PairListTest, RejectsAListOfAnotherVolume) {
  Tensor nbr = upload(randomTable(10, 27, 10, 0.5, 1), 10, 27);
  rt::Stream s(context());
  PairList list = recordPairList(s, nbr, "test map");
  Tensor in(context(), "x", 10, 4), grad_out(context(), "dY", 10, 4), gw(context(), "dW", 4, 4);  // volume 1
  EXPECT_THROW(implicitGemmWeightGradient(s, list, in, grad_out, gw), Error);
}

}  // namespace
}  // namespace lightloc::ops::sparse
