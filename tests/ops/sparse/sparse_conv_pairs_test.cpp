// The sparse convolution over pair lists (ops/sparse/sparse_conv_pairs*.cpp) on lavapipe: the
// forward, the input gradient (transposed) and the weight gradient on random kernel maps against
// the double-precision references (awkward channel counts, empty maps and inputs, one row, several
// tiles, more than 65,535 workgroups, the weight gradient's slabs), determinism, bad shapes, and
// the indirect dispatch's empty offsets.
#include "ops/sparse/pair_list.h"
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_reference.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <string>

namespace lightloc::ops::sparse {
namespace {

using lightloc::test::GpuTest;
using lightloc::test::randomFloats;

struct PairCase {
  uint64_t rows, in_rows;
  uint32_t cin, cout, volume;
};

std::string describePairCase(const PairCase& c) {
  return std::to_string(c.rows) + " rows, " + std::to_string(c.in_rows) + " inputs, " + std::to_string(c.cin) + "->" +
         std::to_string(c.cout) + " x" + std::to_string(c.volume);
}

// A kernel map that, like every map of a coordinate map, is injective per offset: offset k sends
// a random subset of the output rows to distinct input rows (a third of the entries absent).
std::vector<int32_t> injectiveMap(const PairCase& c, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<int32_t> nbr(c.rows * c.volume, -1);
  std::vector<int32_t> inputs(c.in_rows);
  std::iota(inputs.begin(), inputs.end(), 0);
  for (uint32_t k = 0; k < c.volume; ++k) {
    std::shuffle(inputs.begin(), inputs.end(), rng);
    uint64_t used = 0;
    for (uint64_t r = 0; r < c.rows && used < c.in_rows; ++r) {
      if (rng() % 3 != 0) nbr[r * c.volume + k] = inputs[used++];
    }
  }
  return nbr;
}

// Wt[k][j][c] = W[k][c][j]: the transposed weights the input gradient takes.
std::vector<float> transposedWeights(const std::vector<float>& w, const PairCase& c) {
  std::vector<float> t(w.size());
  for (uint32_t k = 0; k < c.volume; ++k) {
    for (uint32_t ci = 0; ci < c.cin; ++ci) {
      for (uint32_t j = 0; j < c.cout; ++j) {
        t[(uint64_t(k) * c.cout + j) * c.cin + ci] = w[(uint64_t(k) * c.cin + ci) * c.cout + j];
      }
    }
  }
  return t;
}

class SparseConvPairsTest : public GpuTest {
 protected:
  struct Results {
    std::vector<float> forward, input_gradient, weight_gradient;
  };

  // Runs the three pair-list products on `nbr` and returns what they computed.
  Results run(const PairCase& c, const std::vector<int32_t>& nbr, const std::vector<float>& x,
              const std::vector<float>& w, const std::vector<float>& b, const std::vector<float>& dy,
              const GemmEpilogue& epilogue_flags, const SparseConvOptions& o, const std::vector<float>* old = nullptr) {
    auto& ctx = context();
    Tensor tn(ctx, "nbr", c.rows, c.volume, DType::I32);
    tn.uploadInts(nbr);
    rt::Stream s(ctx);
    PairList pairs = recordPairList(s, tn, "pairs");
    EXPECT_TRUE(pairs.defined());
    Tensor tx = Tensor::fromHost(ctx, "x", c.in_rows, c.cin, x);
    Tensor tw = Tensor::fromHost(ctx, "W", uint64_t(c.volume) * c.cin, c.cout, w);
    Tensor twt = Tensor::fromHost(ctx, "Wt", uint64_t(c.volume) * c.cout, c.cin, transposedWeights(w, c));
    Tensor tb = Tensor::fromHost(ctx, "b", 1, c.cout, b);
    Tensor tdy = Tensor::fromHost(ctx, "dY", c.rows, c.cout, dy);
    Tensor out = old ? Tensor::fromHost(ctx, "out", c.rows, c.cout, *old) : Tensor(ctx, "out", c.rows, c.cout);
    Tensor dx(ctx, "dX", c.in_rows, c.cin), dw(ctx, "dW", uint64_t(c.volume) * c.cin, c.cout);
    GemmEpilogue e = epilogue_flags;
    e.bias = &tb;
    EXPECT_TRUE(pairListFits(pairs, tx, tw, out, o));
    pairListConv(s, pairs, false, tx, tw, out, e, o);
    pairListConv(s, pairs, true, tdy, twt, dx, {}, o);
    EXPECT_TRUE(pairListWeightGradientFits(pairs, tx, tdy, dw, o));
    pairListWeightGradient(s, pairs, tx, tdy, dw, o);
    s.submitAndWait();
    return {out.download(), dx.download(), dw.download()};
  }

  // Compares the three products with convForwardReference / convBackwardReference.
  void check(const PairCase& c, const SparseConvOptions& o = {}, bool relu = false, bool accumulate = false) {
    SCOPED_TRACE(describePairCase(c) + (relu ? " relu" : "") + (accumulate ? " acc" : "") + ", tile rows " +
                 std::to_string(o.tile_rows));
    const std::vector<int32_t> nbr = injectiveMap(c, 11 + c.rows + c.cin);
    const auto x = randomFloats(c.in_rows * c.cin, 12), w = randomFloats(uint64_t(c.volume) * c.cin * c.cout, 13);
    const auto b = randomFloats(c.cout, 14), dy = randomFloats(c.rows * c.cout, 15);
    const auto old = randomFloats(c.rows * c.cout, 16);
    GemmEpilogue e;
    e.relu = relu;
    e.accumulate = accumulate;
    const Results got = run(c, nbr, x, w, b, dy, e, o, &old);
    std::vector<float> want = convForwardReference(nbr, c.volume, x, c.cin, w, c.cout, b);
    for (uint64_t i = 0; i < want.size(); ++i) {
      if (accumulate) want[i] += old[i];
      if (relu) want[i] = std::max(want[i], 0.0f);
    }
    std::vector<float> gx, gw;
    convBackwardReference(nbr, c.volume, x, c.in_rows, c.cin, w, c.cout, dy, gx, gw);
    lightloc::test::expectClose(got.forward, want, 1e-4, 1e-4, "forward");
    lightloc::test::expectClose(got.input_gradient, gx, 1e-4, 1e-4, "input gradient");
    lightloc::test::expectClose(got.weight_gradient, gw, 1e-4, 1e-4, "weight gradient");
  }
};

TEST_F(SparseConvPairsTest, AwkwardShapesMatchTheReference) {
  const PairCase cases[] = {{1, 1, 1, 1, 1},     {13, 7, 3, 5, 27},   {100, 50, 7, 36, 27}, {37, 20, 33, 70, 27},
                            {64, 64, 64, 64, 8}, {200, 300, 4, 8, 3}, {0, 5, 3, 4, 27},     {9, 0, 5, 6, 27}};
  for (const PairCase& c : cases) check(c);
}

TEST_F(SparseConvPairsTest, EpilogueAndTileRows) {
  const PairCase c{45, 30, 10, 20, 27};
  check(c, {}, true, false);
  check(c, {}, false, true);
  check(c, {}, true, true);
  for (uint32_t rows : {1u, 5u, 16u, 48u}) {
    SparseConvOptions o;
    o.tile_rows = rows;
    check(c, o, true, true);
  }
}

TEST_F(SparseConvPairsTest, MoreThan65535WorkgroupsAndSlabs) {
  // One pair a workgroup: an offset of ~140,000 pairs needs a folded grid, and the weight gradient
  // sums more than one split (131,072 pairs) into slabs.
  SparseConvOptions o;
  o.tile_rows = 1;
  check({210000, 210000, 1, 1, 1}, o);
}

TEST_F(SparseConvPairsTest, RerunsAreBitIdentical) {
  const PairCase c{300, 200, 24, 40, 27};
  const std::vector<int32_t> nbr = injectiveMap(c, 5);
  const auto x = randomFloats(c.in_rows * c.cin, 6), w = randomFloats(uint64_t(c.volume) * c.cin * c.cout, 7);
  const auto b = randomFloats(c.cout, 8), dy = randomFloats(c.rows * c.cout, 9);
  const Results a = run(c, nbr, x, w, b, dy, {}, {}), again = run(c, nbr, x, w, b, dy, {}, {});
  EXPECT_EQ(std::memcmp(a.forward.data(), again.forward.data(), a.forward.size() * 4), 0);
  EXPECT_EQ(std::memcmp(a.input_gradient.data(), again.input_gradient.data(), a.input_gradient.size() * 4), 0);
  EXPECT_EQ(std::memcmp(a.weight_gradient.data(), again.weight_gradient.data(), a.weight_gradient.size() * 4), 0);
}

TEST_F(SparseConvPairsTest, RejectsMismatchedShapesAndUndefinedLists) {
  auto& ctx = context();
  Tensor tn(ctx, "nbr", 4, 27, DType::I32);
  tn.uploadInts(std::vector<int32_t>(4 * 27, -1));
  rt::Stream s(ctx);
  PairList pairs = recordPairList(s, tn, "pairs");
  Tensor x(ctx, "x", 4, 3), w(ctx, "W", 27 * 3, 5), wrong(ctx, "W wrong", 26 * 3, 5), out(ctx, "out", 4, 5);
  EXPECT_THROW(pairListConv(s, pairs, false, x, wrong, out), Error);
  Tensor bias(ctx, "b", 1, 4);
  GemmEpilogue e;
  e.bias = &bias;
  EXPECT_THROW(pairListConv(s, pairs, false, x, w, out, e), Error);
  Tensor dw(ctx, "dW wrong", 27 * 3, 4);
  EXPECT_THROW(pairListWeightGradient(s, pairs, x, out, dw), Error);
  EXPECT_THROW(pairListConv(s, PairList{}, false, x, w, out), Error);
  EXPECT_FALSE(pairListFits(PairList{}, x, w, out));
  SparseConvOptions tiny;
  tiny.max_binding_bytes = 16;  // smaller than the operands: the caller must take another path
  EXPECT_FALSE(pairListFits(pairs, x, w, out, tiny));
  EXPECT_THROW(pairListConv(s, pairs, false, x, w, out, {}, tiny), DeviceError);
}

}  // namespace
}  // namespace lightloc::ops::sparse
