// Row-wise L2 normalisation: forward and backward against references on awkward shapes, backward
// against finite differences, the eps clamp for zero rows, large grids, determinism.
#include "ops/l2norm.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class L2NormTest : public GpuTest {};

TEST_F(L2NormTest, ForwardAndBackwardMatchReferences) {
  auto& ctx = context();
  for (auto [rows, cols] : {std::pair<uint64_t, uint64_t>{0, 3}, {1, 1}, {7, 25}, {33, 5}, {4, 512}}) {
    SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols));
    const auto hx = test::randomFloats(rows * cols, 1 + cols), hdy = test::randomFloats(rows * cols, 2 + cols);
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
    Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, hdy), dx(ctx, "dx", rows, cols);
    rt::Stream s(ctx);
    l2NormalizeForward(s, x, y);
    l2NormalizeBackward(s, x, dy, dx);
    s.submitAndWait();
    test::expectClose(y.download(), l2NormalizeReference(hx, rows, cols), 1e-5, 1e-6, "y");
    test::expectClose(dx.download(), l2NormalizeBackwardReference(hx, hdy, rows, cols), 1e-4, 1e-5, "dx");
  }
}

TEST_F(L2NormTest, BackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 4, cols = 6;
  const auto hx = test::randomFloats(rows * cols, 3), w = test::randomFloats(rows * cols, 4);
  auto loss = [&](const std::vector<float>& xv) {
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, xv), y(ctx, "y", rows, cols);
    rt::Stream s(ctx);
    l2NormalizeForward(s, x, y);
    s.submitAndWait();
    return test::weightedSum(y.download(), w);
  };
  const auto numeric = test::numericGradient(loss, hx, 1e-3);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), dy = Tensor::fromHost(ctx, "dy", rows, cols, w);
  Tensor dx(ctx, "dx", rows, cols);
  rt::Stream s(ctx);
  l2NormalizeBackward(s, x, dy, dx);
  s.submitAndWait();
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(dx.download(), numeric, 5e-3, 5e-3, &worst)) << "element " << worst;
}

TEST_F(L2NormTest, ZeroRowsAreClampedByEps) {
  auto& ctx = context();
  const std::vector<float> hx = {0, 0, 0, 3, 4, 0}, hdy = {1, -2, 0.5f, 1, 1, 1};
  Tensor x = Tensor::fromHost(ctx, "x", 2, 3, hx), y(ctx, "y", 2, 3);
  Tensor dy = Tensor::fromHost(ctx, "dy", 2, 3, hdy), dx(ctx, "dx", 2, 3);
  rt::Stream s(ctx);
  l2NormalizeForward(s, x, y);
  l2NormalizeBackward(s, x, dy, dx);
  s.submitAndWait();
  EXPECT_EQ(y.download(), (std::vector<float>{0, 0, 0, 0.6f, 0.8f, 0}));
  const auto g = dx.download();
  EXPECT_FLOAT_EQ(g[0], 1e12f);  // below eps the map is x / eps: linear
  EXPECT_FLOAT_EQ(g[1], -2e12f);
  test::expectClose(g, l2NormalizeBackwardReference(hx, hdy, 2, 3), 1e-5, 1e-6, "dx");
}

TEST_F(L2NormTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 3, cols = 1;  // one row per invocation: > 65,535 groups of 64
  std::vector<float> hx(rows * cols, -0.5f);
  hx.back() = 2.0f;
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
  rt::Stream s(ctx);
  l2NormalizeForward(s, x, y);
  s.submitAndWait();
  const auto got = y.download();
  EXPECT_EQ(got[65535 * 64 + 1], -1.0f);
  EXPECT_EQ(got.back(), 1.0f);
}

TEST_F(L2NormTest, DeterministicBitIdentical) {
  auto& ctx = context();
  const uint64_t rows = 500, cols = 37;
  const auto hx = test::randomFloats(rows * cols, 7), hdy = test::randomFloats(rows * cols, 8);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), dy = Tensor::fromHost(ctx, "dy", rows, cols, hdy);
  std::vector<std::vector<float>> runs;
  for (int run = 0; run < 2; ++run) {
    Tensor y(ctx, "y", rows, cols), dx(ctx, "dx", rows, cols);
    rt::Stream s(ctx);
    l2NormalizeForward(s, x, y);
    l2NormalizeBackward(s, x, dy, dx);
    s.submitAndWait();
    auto all = y.download();
    for (float v : dx.download()) all.push_back(v);
    runs.push_back(all);
  }
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * 4));
}

TEST_F(L2NormTest, BadArgumentsAreErrors) {
  auto& ctx = context();
  Tensor x(ctx, "logits", 3, 4), y(ctx, "y", 3, 5);
  rt::Stream s(ctx);
  try {
    l2NormalizeForward(s, x, y);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("logits"), std::string::npos) << e.what();
  }
  Tensor z(ctx, "z", 3, 4);
  EXPECT_THROW(l2NormalizeForward(s, x, z, 0.0f), InputError);
}

}  // namespace
}  // namespace lightloc::ops
