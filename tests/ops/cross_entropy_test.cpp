// Label-smoothing cross-entropy against a hand-computed example, the double reference on awkward
// shapes, finite differences, determinism, bad labels and shape errors.
#include "ops/cross_entropy.h"

#include "base/error.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <random>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class CrossEntropyTest : public GpuTest {};

struct GpuResult {
  float loss = 0;
  int32_t correct = 0;
  std::vector<float> grad;
};

GpuResult run(rt::Context& ctx, const std::vector<float>& z, uint64_t rows, uint64_t cols,
              const std::vector<int32_t>& labels, float eps = kLabelSmoothing, bool want_grad = true) {
  Tensor logits = Tensor::fromHost(ctx, "logits", rows, cols, z), lab(ctx, "labels", 1, rows, DType::I32);
  lab.uploadInts(labels);
  Tensor loss(ctx, "loss", 1, 1), correct(ctx, "correct", 1, 1, DType::I32), grad(ctx, "grad", rows, cols);
  rt::Stream s(ctx);
  crossEntropy(s, logits, lab, eps, loss, correct, want_grad ? &grad : nullptr);
  s.submitAndWait();
  return {loss.download()[0], correct.downloadInts()[0], grad.download()};
}

std::vector<int32_t> randomLabels(uint64_t rows, uint64_t cols, uint64_t seed) {
  std::mt19937 rng(static_cast<uint32_t>(seed));
  std::vector<int32_t> y(rows);
  for (auto& v : y) v = static_cast<int32_t>(rng() % cols);
  return y;
}

TEST_F(CrossEntropyTest, HandComputedThreeClassExample) {
  // Row 0: z = (1, 2, 3), label 0. lse = log(e + e^2 + e^3) = 3.4076059644;
  //   -log p = (2.4076059644, 1.4076059644, 0.4076059644), mean 1.4076059644;
  //   loss = 0.9 * 2.4076059644 + 0.1 * 1.4076059644 = 2.3076059644; argmax 2: wrong.
  //   p = (0.0900305732, 0.2447284711, 0.6652409558), target = (0.9333333, 0.0333333, 0.0333333).
  // Row 1: z = (2, 0, 2), label 0. lse = 2 + log(2 + e^-2) = 2.7586236757;
  //   loss = 0.9 * 0.7586236757 + 0.1 * (2.7586236757 - 4/3) = 0.8252903423; argmax 0 (first tie): right.
  // Mean loss = (2.3076059644 + 0.8252903423) / 2 = 1.5664481534; gradients are (p - target) / 2.
  auto& ctx = context();
  const GpuResult r = run(ctx, {1, 2, 3, 2, 0, 2}, 2, 3, {0, 0});
  EXPECT_NEAR(r.loss, 1.5664481534, 1e-6);
  EXPECT_EQ(r.correct, 1);
  const std::vector<float> want = {-0.8433027602f / 2, 0.2113951377f / 2, 0.6319076224f / 2,
                                   -0.4650228025f / 2, 0.0300456050f / 2, 0.4349771975f / 2};
  test::expectClose(r.grad, want, 1e-5, 1e-7, "hand-computed gradient");
}

TEST_F(CrossEntropyTest, AwkwardShapesMatchReference) {
  auto& ctx = context();
  const std::pair<uint64_t, uint64_t> shapes[] = {{1, 1}, {1, 3}, {7, 25}, {33, 5}, {512, 100}, {200001, 3}};
  for (auto [rows, cols] : shapes) {
    SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols));
    const auto z = test::randomFloats(rows * cols, rows + cols, -4.0f, 4.0f);
    const auto y = randomLabels(rows, cols, rows * 5 + cols);
    const GpuResult got = run(ctx, z, rows, cols, y);
    const CrossEntropyResult want = crossEntropyReference(z, rows, cols, y, kLabelSmoothing);
    EXPECT_NEAR(got.loss, want.loss, 1e-5 * (1 + std::abs(want.loss)));
    EXPECT_EQ(got.correct, want.correct);
    test::expectClose(got.grad, want.grad, 1e-4, 1e-6 / double(rows), "grad");
  }
}

TEST_F(CrossEntropyTest, ManyClassesStayInsideTheLoopLimit) {
  // 10,000 classes: 32 rows per lane would be ~480k loop iterations, far beyond lavapipe's 65,535.
  auto& ctx = context();
  const uint64_t rows = 70, cols = 10000;
  const auto z = test::randomFloats(rows * cols, 12, -4.0f, 4.0f);
  const auto y = randomLabels(rows, cols, 13);
  const GpuResult got = run(ctx, z, rows, cols, y);
  const CrossEntropyResult want = crossEntropyReference(z, rows, cols, y, kLabelSmoothing);
  EXPECT_NEAR(got.loss, want.loss, 1e-5 * (1 + std::abs(want.loss)));
  EXPECT_EQ(got.correct, want.correct);
  test::expectClose(got.grad, want.grad, 1e-4, 1e-9, "grad");
}

TEST_F(CrossEntropyTest, ZeroRowsGiveZero) {
  auto& ctx = context();
  const GpuResult r = run(ctx, {}, 0, 4, {});
  EXPECT_EQ(r.loss, 0.0f);
  EXPECT_EQ(r.correct, 0);
}

TEST_F(CrossEntropyTest, WithoutSmoothingIsPlainNll) {
  auto& ctx = context();
  // z = (0, ln 3): p = (1/4, 3/4); label 1: loss = -ln(3/4).
  const GpuResult r = run(ctx, {0.0f, std::log(3.0f)}, 1, 2, {1}, 0.0f, false);
  EXPECT_NEAR(r.loss, -std::log(0.75), 1e-6);
  EXPECT_EQ(r.correct, 1);
}

TEST_F(CrossEntropyTest, GradientMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 5, cols = 7;
  const auto z = test::randomFloats(rows * cols, 3, -2.0f, 2.0f);
  const auto y = randomLabels(rows, cols, 4);
  auto loss = [&](const std::vector<float>& zp) { return double(run(ctx, zp, rows, cols, y, 0.1f, false).loss); };
  const auto numeric = test::numericGradient(loss, z, 1e-2);
  const auto analytic = run(ctx, z, rows, cols, y).grad;
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 2e-2, 2e-4, &worst))
      << "element " << worst << ": " << analytic[worst] << " vs " << numeric[worst];
}

TEST_F(CrossEntropyTest, BadLabelMakesTheLossNaN) {
  auto& ctx = context();
  const GpuResult r = run(ctx, {1, 2, 3, 4, 5, 6}, 2, 3, {1, 3});
  EXPECT_TRUE(std::isnan(r.loss));
  EXPECT_EQ(r.grad[3], 0.0f);
  EXPECT_NE(r.grad[0], 0.0f);
  EXPECT_TRUE(std::isnan(run(ctx, {1, 2, 3}, 1, 3, {-1}).loss));
}

TEST_F(CrossEntropyTest, Deterministic) {
  auto& ctx = context();
  const auto z = test::randomFloats(70000 * 25, 9, -3.0f, 3.0f);
  const auto y = randomLabels(70000, 25, 10);
  const GpuResult a = run(ctx, z, 70000, 25, y), b = run(ctx, z, 70000, 25, y);
  EXPECT_EQ(0, std::memcmp(&a.loss, &b.loss, 4));
  EXPECT_EQ(0, std::memcmp(a.grad.data(), b.grad.data(), a.grad.size() * 4));
}

TEST_F(CrossEntropyTest, BadShapesAreErrors) {
  auto& ctx = context();
  Tensor logits(ctx, "cls_logits", 4, 25), labels(ctx, "cls_labels", 1, 3, DType::I32);
  Tensor float_labels(ctx, "cls_labels", 1, 4), loss(ctx, "loss", 1, 1), correct(ctx, "correct", 1, 1, DType::I32);
  rt::Stream s(ctx);
  EXPECT_THROW(crossEntropy(s, logits, labels, 0.1f, loss, correct), Error);
  EXPECT_THROW(crossEntropy(s, logits, float_labels, 0.1f, loss, correct), Error);
  Tensor good_labels(ctx, "cls_labels", 1, 4, DType::I32);
  EXPECT_THROW(crossEntropy(s, logits, good_labels, 1.5f, loss, correct), Error);
  EXPECT_THROW(crossEntropy(s, logits, good_labels, 0.1f, correct, loss), Error);
}

}  // namespace
}  // namespace lightloc::ops
