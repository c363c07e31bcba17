// The fused regression-head step: one submit and at most 100 dispatches per step, of which exactly
// 3 are clipping and AdamW (the head's parameters are packed into one arena), clipping sees
// the true gradients, bit-identical replays, and training a small head on a synthetic regression
// task lowers its L1 loss below 30 % of the initial value (fails when any part of the step is wrong).
#include "lightloc/train/scr_step.h"

#include "base/error.h"
#include "ops/l1_loss.h"
#include "ops/nn/module.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <random>

namespace lightloc::train {
namespace {

using test::GpuTest;

// A synthetic regression problem: y = A x + 0.5 |x_0| per row, x uniform in [-1, 1).
struct Batch {
  ops::Tensor x, target;
};

Batch makeBatch(rt::Context& ctx, uint64_t rows, uint64_t channels, uint64_t seed) {
  const auto hx = test::randomFloats(rows * channels, seed);
  const auto a = test::randomFloats(3 * channels, 999, -0.5f, 0.5f);  // the same map for every batch
  std::vector<float> y(rows * 3);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t j = 0; j < 3; ++j) {
      double acc = 0.5 * std::abs(hx[r * channels]);
      for (uint64_t c = 0; c < channels; ++c) acc += a[j * channels + c] * hx[r * channels + c];
      y[r * 3 + j] = static_cast<float>(acc);
    }
  }
  return {ops::Tensor::fromHost(ctx, "x", rows, channels, hx), ops::Tensor::fromHost(ctx, "target", rows, 3, y)};
}

model::RegressorHeadConfig smallHead(uint64_t seed) {
  model::RegressorHeadConfig config;
  config.channels = 16;
  config.hidden = 32;
  config.seed = seed;
  return config;
}

ScrStepConfig stepConfig(uint64_t total_steps) {
  ScrStepConfig config;
  config.schedule.total_steps = total_steps;
  return config;
}

class ScrStepTest : public GpuTest {};

// Dispatches of the step's forward, L1 loss and backward alone, recorded the same way.
size_t modelDispatches(rt::Context& ctx, model::RegressorHead& head, const Batch& batch) {
  rt::Stream stream(ctx);
  ops::Tensor row_loss(ctx, "row_loss", 1, batch.x.rows()), mean_loss(ctx, "mean_loss", 1, 1);
  ops::Tensor grad_pred(ctx, "grad_pred", batch.x.rows(), 3);
  const ops::Tensor& pred = head.forward(stream, batch.x, {true, nullptr});
  ops::l1Loss(stream, pred, batch.target, row_loss, mean_loss, &grad_pred);
  head.backward(stream, grad_pred, {false, false});
  const size_t dispatches = stream.pendingDispatches();
  stream.submitAndWait();
  return dispatches;
}

TEST_F(ScrStepTest, OneSubmitAndAtMost100DispatchesPerStep) {
  auto& ctx = context();
  model::RegressorHead head(ctx, smallHead(1));
  ScrTrainStep step(ctx, head, stepConfig(10));
  EXPECT_EQ(step.arena().parameterCount(), 24u);  // 12 Linear layers, all packed
  const Batch batch = makeBatch(ctx, 300, 16, 1);
  const size_t model_dispatches = modelDispatches(ctx, head, batch);
  rt::Stream stream(ctx);
  for (int i = 0; i < 2; ++i) {
    const uint64_t submits = stream.totalSubmits();
    const ScrStepResult r = step.run(stream, batch.x, batch.target);
    EXPECT_EQ(stream.totalSubmits(), submits + 1);
    EXPECT_LE(r.dispatches, 100u);
    EXPECT_GT(r.dispatches, 20u);  // 12 Linear layers forward and backward really were recorded
    // Clipping (norm + finish) and AdamW over the flat arena: 3 on every device (it was 49 on
    // lavapipe, one dispatch per parameter tensor). The model's own count is measured, not fixed,
    // because layer fusions change it.
    EXPECT_EQ(r.dispatches, model_dispatches + 3);
    EXPECT_TRUE(std::isfinite(r.loss));
  }
  EXPECT_EQ(step.stepsDone(), 2u);
}

TEST_F(ScrStepTest, ClippingSeesTheTrueGradients) {
  auto& ctx = context();
  model::RegressorHead head(ctx, smallHead(2));
  ScrTrainStep step(ctx, head, stepConfig(10));
  const Batch batch = makeBatch(ctx, 200, 16, 2);
  rt::Stream stream(ctx);
  const ScrStepResult r = step.run(stream, batch.x, batch.target);
  // The gradients stay unscaled (the clip factor is fused into AdamW): their norm is the reported one.
  double sum = 0.0;
  for (ops::Parameter* p : ops::parameters(head)) {
    for (float g : p->grad.download()) sum += double(g) * g;
  }
  EXPECT_GT(r.grad_norm, 0.0);
  EXPECT_NEAR(r.grad_norm, std::sqrt(sum), 1e-4 * std::sqrt(sum));
  EXPECT_DOUBLE_EQ(r.lr, ops::oneCycleLr(stepConfig(10).schedule, 0));
}

TEST_F(ScrStepTest, ReplaysAreBitIdentical) {
  auto& ctx = context();
  std::vector<std::vector<float>> runs[2];
  for (auto& run : runs) {
    model::RegressorHead head(ctx, smallHead(3));
    ScrTrainStep step(ctx, head, stepConfig(10));
    const Batch batch = makeBatch(ctx, 257, 16, 3);
    rt::Stream stream(ctx);
    for (int i = 0; i < 3; ++i) step.run(stream, batch.x, batch.target);
    for (ops::Parameter* p : ops::parameters(head)) run.push_back(p->value.download());
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  for (size_t i = 0; i < runs[0].size(); ++i) {
    ASSERT_EQ(runs[0][i].size(), runs[1][i].size());
    EXPECT_EQ(std::memcmp(runs[0][i].data(), runs[1][i].data(), runs[0][i].size() * 4), 0) << "tensor " << i;
  }
}

TEST_F(ScrStepTest, TrainingLowersTheL1Loss) {
  auto& ctx = context();
  const uint64_t steps = 150;
  model::RegressorHead head(ctx, smallHead(4));
  ScrTrainStep step(ctx, head, stepConfig(steps));
  const Batch batches[2] = {makeBatch(ctx, 1024, 16, 10), makeBatch(ctx, 1024, 16, 11)};
  rt::Stream stream(ctx);
  double initial = 0.0, last = 0.0;
  for (uint64_t i = 0; i < steps; ++i) {
    const Batch& b = batches[i % 2];
    const ScrStepResult r = step.run(stream, b.x, b.target);
    ASSERT_TRUE(std::isfinite(r.loss)) << "step " << i;
    if (i == 0) initial = r.loss;
    last = r.loss;
  }
  EXPECT_GT(initial, 0.5);  // the task is not trivially solved by the initial weights
  EXPECT_LT(last, 0.3 * initial) << "initial " << initial << " after " << steps << " steps " << last;
}

TEST_F(ScrStepTest, MismatchedTargetsAndSchedulesAreRefused) {
  auto& ctx = context();
  model::RegressorHead head(ctx, smallHead(5));
  EXPECT_THROW(ScrTrainStep(ctx, head, stepConfig(0)), InputError);
  ScrTrainStep step(ctx, head, stepConfig(1));
  const Batch batch = makeBatch(ctx, 8, 16, 5);
  ops::Tensor wrong(ctx, "wrong", 7, 3);
  rt::Stream stream(ctx);
  EXPECT_THROW(step.record(stream, batch.x, wrong), Error);
  step.run(stream, batch.x, batch.target);
  EXPECT_THROW(step.run(stream, batch.x, batch.target), InputError);  // past the schedule's last step
}

}  // namespace
}  // namespace lightloc::train
