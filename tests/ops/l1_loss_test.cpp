// L1 loss against the double reference on awkward shapes, finite differences away from the kinks,
// the sign-at-zero convention, determinism and shape errors.
#include "ops/l1_loss.h"

#include "base/error.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class L1LossTest : public GpuTest {};

struct GpuResult {
  std::vector<float> row_loss;
  float mean = 0;
  std::vector<float> grad;
};

GpuResult run(rt::Context& ctx, const std::vector<float>& pred, const std::vector<float>& target, uint64_t rows,
              uint64_t cols, bool want_grad = true) {
  Tensor p = Tensor::fromHost(ctx, "pred", rows, cols, pred), t = Tensor::fromHost(ctx, "target", rows, cols, target);
  Tensor row_loss(ctx, "row_loss", 1, rows), mean(ctx, "mean", 1, 1), grad(ctx, "grad", rows, cols);
  rt::Stream s(ctx);
  l1Loss(s, p, t, row_loss, mean, want_grad ? &grad : nullptr);
  s.submitAndWait();
  return {row_loss.download(), mean.download()[0], grad.download()};
}

TEST_F(L1LossTest, AwkwardShapesMatchReference) {
  auto& ctx = context();
  const std::pair<uint64_t, uint64_t> shapes[] = {{1, 1}, {1, 3}, {31, 3}, {33, 5}, {65536, 3}, {300007, 3}};
  for (auto [rows, cols] : shapes) {
    SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols));
    const auto pred = test::randomFloats(rows * cols, rows + cols, -50.0f, 50.0f);
    const auto target = test::randomFloats(rows * cols, rows * 3 + cols, -50.0f, 50.0f);
    const GpuResult got = run(ctx, pred, target, rows, cols);
    const L1LossResult want = l1LossReference(pred, target, rows, cols);
    test::expectClose(got.row_loss, want.row_loss, 1e-6, 1e-5, "row loss");
    EXPECT_NEAR(got.mean, want.mean, 1e-5 * want.mean);
    test::expectClose(got.grad, want.grad, 1e-6, 0, "grad");
  }
}

TEST_F(L1LossTest, ZeroRowsGiveZeroMean) {
  auto& ctx = context();
  EXPECT_EQ(run(ctx, {}, {}, 0, 3).mean, 0.0f);
}

TEST_F(L1LossTest, SignIsZeroWhereEqual) {
  auto& ctx = context();
  const GpuResult r = run(ctx, {1, 2, 3, 4, 5, 6}, {1, 0, 5, 4, 5, 7}, 2, 3);
  EXPECT_EQ(r.row_loss, (std::vector<float>{4, 1}));
  EXPECT_FLOAT_EQ(r.mean, 2.5f);
  EXPECT_EQ(r.grad, (std::vector<float>{0, 0.5f, -0.5f, 0, 0, -0.5f}));
}

TEST_F(L1LossTest, GradientMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 6, cols = 3;
  auto pred = test::randomFloats(rows * cols, 1);
  const auto target = test::randomFloats(rows * cols, 2);
  // Keep every |pred - target| well above eps so no difference crosses the kink at 0.
  for (size_t i = 0; i < pred.size(); ++i) {
    if (std::abs(pred[i] - target[i]) < 0.05f) pred[i] = target[i] + 0.1f;
  }
  auto loss = [&](const std::vector<float>& pp) { return double(run(ctx, pp, target, rows, cols, false).mean); };
  const auto numeric = test::numericGradient(loss, pred, 1e-2);
  const auto analytic = run(ctx, pred, target, rows, cols).grad;
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 1e-2, 1e-4, &worst))
      << "element " << worst << ": " << analytic[worst] << " vs " << numeric[worst];
}

TEST_F(L1LossTest, Deterministic) {
  auto& ctx = context();
  const auto pred = test::randomFloats(100000 * 3, 5, -10.0f, 10.0f), target = test::randomFloats(100000 * 3, 6);
  const GpuResult a = run(ctx, pred, target, 100000, 3), b = run(ctx, pred, target, 100000, 3);
  EXPECT_EQ(0, std::memcmp(&a.mean, &b.mean, 4));
  EXPECT_EQ(0, std::memcmp(a.row_loss.data(), b.row_loss.data(), a.row_loss.size() * 4));
}

TEST_F(L1LossTest, BadShapesAreErrors) {
  auto& ctx = context();
  Tensor pred(ctx, "pred_xyz", 10, 3), target(ctx, "gt_xyz", 10, 2), good_target(ctx, "gt_xyz", 10, 3);
  Tensor row_loss(ctx, "row_loss", 1, 10), short_rows(ctx, "row_loss", 1, 9), mean(ctx, "mean", 1, 1);
  rt::Stream s(ctx);
  EXPECT_THROW(l1Loss(s, pred, target, row_loss, mean), Error);
  EXPECT_THROW(l1Loss(s, pred, good_target, short_rows, mean), Error);
  EXPECT_THROW(l1Loss(s, pred, good_target, row_loss, row_loss), Error);
}

}  // namespace
}  // namespace lightloc::ops
