// Row gather and its scatter-add backward: repeated indices, untouched rows, accumulation,
// finite differences, determinism, large grids, bad indices.
#include "ops/gather.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class GatherTest : public GpuTest {};

TEST_F(GatherTest, GatherAndScatterWithRepeatedIndicesMatchReferences) {
  auto& ctx = context();
  struct Case {
    uint64_t source_rows, cols;
    std::vector<int32_t> index;
  };
  const std::vector<Case> cases = {{4, 3, {2, 2, 0, 2, 3, 0}},  // row 1 is never gathered
                                   {1, 1, {0, 0, 0}},
                                   {5, 7, {}},  // nothing gathered: dX = 0
                                   {3, 513, {1, 0, 1, 2, 1}},
                                   {0, 4, {}}};
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.index.size()) + " rows of " + std::to_string(c.source_rows) + " x " +
                 std::to_string(c.cols));
    const uint64_t n = c.index.size();
    const auto hin = test::randomFloats(c.source_rows * c.cols, 1), hdout = test::randomFloats(n * c.cols, 2);
    const GatherIndex index = GatherIndex::build(ctx, "voxel_frame", c.index, c.source_rows);
    Tensor in = Tensor::fromHost(ctx, "in", c.source_rows, c.cols, hin), out(ctx, "out", n, c.cols);
    Tensor dout = Tensor::fromHost(ctx, "dout", n, c.cols, hdout);
    Tensor din = Tensor::fromHost(ctx, "din", c.source_rows, c.cols, test::randomFloats(c.source_rows * c.cols, 3));
    rt::Stream s(ctx);
    gatherRows(s, in, index, out);
    scatterAddRows(s, dout, index, din);
    s.submitAndWait();
    EXPECT_EQ(out.download(), gatherReference(hin, c.cols, c.index));
    test::expectClose(din.download(), scatterAddReference(hdout, c.cols, c.index, c.source_rows), 1e-6, 1e-6, "din");
  }
}

TEST_F(GatherTest, ScatterAccumulatesOntoExistingGradient) {
  auto& ctx = context();
  const std::vector<int32_t> idx = {1, 1, 0, 1};
  const auto hdout = test::randomFloats(4 * 5, 1), hdin = test::randomFloats(3 * 5, 2);
  const GatherIndex index = GatherIndex::build(ctx, "idx", idx, 3);
  Tensor dout = Tensor::fromHost(ctx, "dout", 4, 5, hdout), din = Tensor::fromHost(ctx, "din", 3, 5, hdin);
  rt::Stream s(ctx);
  scatterAddRows(s, dout, index, din, true);
  s.submitAndWait();
  auto want = scatterAddReference(hdout, 5, idx, 3);
  for (size_t i = 0; i < want.size(); ++i) want[i] += hdin[i];
  test::expectClose(din.download(), want, 1e-6, 1e-6, "din accumulated");
}

TEST_F(GatherTest, ScatterIsTheGradientOfGather) {
  auto& ctx = context();
  const std::vector<int32_t> idx = {2, 0, 2, 2, 1};
  const uint64_t cols = 3;
  const auto hin = test::randomFloats(3 * cols, 1), w = test::randomFloats(idx.size() * cols, 2);
  const GatherIndex index = GatherIndex::build(ctx, "idx", idx, 3);
  auto loss = [&](const std::vector<float>& x) {
    Tensor in = Tensor::fromHost(ctx, "in", 3, cols, x), out(ctx, "out", idx.size(), cols);
    rt::Stream s(ctx);
    gatherRows(s, in, index, out);
    s.submitAndWait();
    return test::weightedSum(out.download(), w);
  };
  const auto numeric = test::numericGradient(loss, hin);
  Tensor dout = Tensor::fromHost(ctx, "dout", idx.size(), cols, w), din(ctx, "din", 3, cols);
  rt::Stream s(ctx);
  scatterAddRows(s, dout, index, din);
  s.submitAndWait();
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(din.download(), numeric, 1e-3, 1e-3, &worst)) << "element " << worst;
}

TEST_F(GatherTest, ScatterIsDeterministicWithManyRepeats) {
  auto& ctx = context();
  std::vector<int32_t> idx(5000);
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = static_cast<int32_t>((i * 7919) % 3);
  const auto hdout = test::randomFloats(idx.size() * 9, 4);
  const GatherIndex index = GatherIndex::build(ctx, "idx", idx, 3);
  Tensor dout = Tensor::fromHost(ctx, "dout", idx.size(), 9, hdout);
  Tensor d1(ctx, "d1", 3, 9), d2(ctx, "d2", 3, 9);
  rt::Stream s(ctx);
  scatterAddRows(s, dout, index, d1);
  s.submitAndWait();
  scatterAddRows(s, dout, index, d2);
  s.submitAndWait();
  const auto a = d1.download(), b = d2.download();
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * 4));
  test::expectClose(a, scatterAddReference(hdout, 9, idx, 3), 1e-5, 1e-5, "din");
}

TEST_F(GatherTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t n = 65536 * 64 + 4;  // one output vec4 per row: > 65,535 groups of 64
  std::vector<int32_t> idx(n);
  for (uint64_t i = 0; i < n; ++i) idx[i] = static_cast<int32_t>(i % 7);
  const auto hin = test::randomFloats(7, 5);
  const GatherIndex index = GatherIndex::build(ctx, "idx", idx, 7);
  Tensor in = Tensor::fromHost(ctx, "in", 7, 1, hin), out(ctx, "out", n, 1);
  rt::Stream s(ctx);
  gatherRows(s, in, index, out);
  s.submitAndWait();
  const auto got = out.download();
  for (uint64_t i : {uint64_t{0}, uint64_t{65535 * 64 + 1}, n - 1}) EXPECT_EQ(got[i], hin[i % 7]) << i;
}

TEST_F(GatherTest, BadIndicesAndShapesAreErrors) {
  auto& ctx = context();
  const std::vector<int32_t> bad = {0, 3, 1};
  try {
    GatherIndex::build(ctx, "batch_of_voxel", bad, 3);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("batch_of_voxel"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("entry 1"), std::string::npos) << e.what();
  }
  const std::vector<int32_t> negative = {-1};
  EXPECT_THROW(GatherIndex::build(ctx, "idx", negative, 3), InputError);
  const GatherIndex index = GatherIndex::build(ctx, "idx", std::vector<int32_t>{0, 1}, 2);
  Tensor in(ctx, "frame_features", 3, 4), out(ctx, "out", 2, 4);
  rt::Stream s(ctx);
  EXPECT_THROW(gatherRows(s, in, index, out), Error);
}

}  // namespace
}  // namespace lightloc::ops
