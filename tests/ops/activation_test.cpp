// ReLU forward/backward against references and finite differences, in place, large grids,
// determinism; the residual gradient accumulation.
#include "ops/activation.h"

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

class ActivationTest : public GpuTest {};

TEST_F(ActivationTest, ReluForwardAndBackwardMatchReferences) {
  auto& ctx = context();
  for (auto [rows, cols] : {std::pair<uint64_t, uint64_t>{0, 3}, {1, 1}, {7, 13}, {50, 537}, {3, 4}}) {
    SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols));
    const auto hx = test::randomFloats(rows * cols, 1 + cols), hdy = test::randomFloats(rows * cols, 2 + cols);
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
    Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, hdy), dx(ctx, "dx", rows, cols);
    rt::Stream s(ctx);
    reluForward(s, x, y);
    reluBackward(s, dy, y, dx);
    s.submitAndWait();
    const auto want_y = reluReference(hx);
    EXPECT_EQ(y.download(), want_y);
    EXPECT_EQ(dx.download(), reluBackwardReference(hdy, want_y));
  }
}

TEST_F(ActivationTest, ReluBackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 6, cols = 7;
  const auto hx = test::randomFloats(rows * cols, 5), w = test::randomFloats(rows * cols, 6);
  auto loss = [&](const std::vector<float>& xv) {
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, xv), y(ctx, "y", rows, cols);
    rt::Stream s(ctx);
    reluForward(s, x, y);
    s.submitAndWait();
    return test::weightedSum(y.download(), w);
  };
  const double eps = 1e-2;
  std::vector<size_t> away_from_kink;
  for (size_t i = 0; i < hx.size(); ++i)
    if (std::abs(hx[i]) > 2 * eps) away_from_kink.push_back(i);
  ASSERT_GT(away_from_kink.size(), hx.size() / 2);
  const auto numeric = test::numericGradient(loss, hx, eps, away_from_kink);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, w), dx(ctx, "dx", rows, cols);
  rt::Stream s(ctx);
  reluForward(s, x, y);
  reluBackward(s, dy, y, dx);
  s.submitAndWait();
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(dx.download(), numeric, 1e-3, 1e-3, &worst, away_from_kink)) << "element " << worst;
}

TEST_F(ActivationTest, InPlaceLargeGridAndDeterministic) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 4, cols = 1;  // one vec4 per row: > 65,535 groups of 64
  const auto hx = test::randomFloats(rows * cols, 9);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx);
  rt::Stream s(ctx);
  reluForward(s, x, x);
  s.submitAndWait();
  const auto got = x.download();
  const auto want = reluReference(hx);
  ASSERT_EQ(got.size(), want.size());
  EXPECT_EQ(0, std::memcmp(got.data(), want.data(), got.size() * 4));
}

TEST_F(ActivationTest, AccumulateGradientAddsIntoTheTarget) {
  auto& ctx = context();
  const auto hg = test::randomFloats(5 * 3, 1), hinto = test::randomFloats(5 * 3, 2);
  Tensor g = Tensor::fromHost(ctx, "g", 5, 3, hg), into = Tensor::fromHost(ctx, "into", 5, 3, hinto);
  rt::Stream s(ctx);
  accumulateGradient(s, g, into);
  s.submitAndWait();
  std::vector<float> want(hg.size());
  for (size_t i = 0; i < want.size(); ++i) want[i] = hg[i] + hinto[i];
  test::expectClose(into.download(), want, 1e-6, 1e-7, "into");
}

TEST_F(ActivationTest, ShapeMismatchNamesTheTensors) {
  auto& ctx = context();
  Tensor dy(ctx, "upstream", 3, 4), y(ctx, "relu_out", 4, 3), dx(ctx, "dx", 3, 4);
  rt::Stream s(ctx);
  try {
    reluBackward(s, dy, y, dx);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("relu_out"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::ops
