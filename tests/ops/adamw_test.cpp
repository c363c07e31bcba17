// AdamW against a double reimplementation of PyTorch's formulas over 10 steps (weight decay, a
// changing learning rate), a new learning rate written after recording, fused clipping, the
// dispatch count, a tensor needing > 65,535 workgroups, and bad configurations.
#include "ops/adamw.h"

#include "base/error.h"
#include "ops/grad_clip.h"
#include "ops/nn/schedule.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class AdamWTest : public GpuTest {};

using Shape = std::pair<uint64_t, uint64_t>;

struct Model {
  std::vector<Tensor> params, grads;
  std::vector<std::vector<double>> p, m, v;  // reference state
};

Model makeModel(rt::Context& ctx, const std::vector<Shape>& shapes, uint64_t seed) {
  Model model;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const auto [r, c] = shapes[i];
    const auto init = test::randomFloats(r * c, seed + i);
    const std::string index = std::to_string(i);
    model.params.push_back(Tensor::fromHost(ctx, std::string("w").append(index), r, c, init));
    model.grads.emplace_back(ctx, std::string("dw").append(index), r, c);
    model.p.emplace_back(init.begin(), init.end());
    model.m.emplace_back(r * c, 0.0);
    model.v.emplace_back(r * c, 0.0);
  }
  return model;
}

std::vector<float> toFloat(const std::vector<double>& d) { return std::vector<float>(d.begin(), d.end()); }

const std::vector<Shape> kAdamShapes = {{0, 4},  {1, 1}, {7, 5},   {1, 537}, {300, 13}, {3, 3},
                                        {64, 2}, {5, 1}, {1, 100}, {33, 9},  {2, 1074}};  // 11 tensors

TEST_F(AdamWTest, TenStepsMatchPyTorchFormulas) {
  auto& ctx = context();
  for (uint32_t slots : {1u, 8u}) {
    SCOPED_TRACE("tensors per dispatch " + std::to_string(slots));
    Model model = makeModel(ctx, kAdamShapes, 10);
    AdamW opt(ctx, model.params, model.grads, AdamWConfig{}, slots);
    const OneCycleConfig schedule{5e-3, 10};
    for (uint64_t step = 1; step <= 10; ++step) {
      const float lr = static_cast<float>(oneCycleLr(schedule, step - 1));
      std::vector<std::vector<float>> grads;
      for (size_t i = 0; i < kAdamShapes.size(); ++i) {
        // Gradients of mixed magnitudes, including exact zeros, as real heads produce.
        auto g = test::randomFloats(model.grads[i].numel(), step * 100 + i, -1.0f, 1.0f);
        for (size_t k = 0; k < g.size(); ++k) g[k] = k % 7 == 0 ? 0.0f : g[k] * std::pow(10.0f, float(k % 5) - 3);
        model.grads[i].upload(g);
        grads.push_back(g);
      }
      opt.setStep(step, lr);
      rt::Stream s(ctx);
      opt.record(s);
      s.submitAndWait();
      for (size_t i = 0; i < kAdamShapes.size(); ++i) {
        adamwReferenceStep(model.p[i], grads[i], model.m[i], model.v[i], step, lr, AdamWConfig{});
      }
    }
    for (size_t i = 0; i < kAdamShapes.size(); ++i) {
      SCOPED_TRACE("tensor " + std::to_string(i));
      test::expectClose(model.params[i].download(), toFloat(model.p[i]), 1e-5, 1e-6, "param");
      // m and v are running sums of gradients of either sign: float rounding is absolute, not relative.
      test::expectClose(opt.firstMoments()[i].download(), toFloat(model.m[i]), 1e-4, 1e-6, "m");
      test::expectClose(opt.secondMoments()[i].download(), toFloat(model.v[i]), 1e-4, 1e-8, "v");
    }
  }
}

TEST_F(AdamWTest, LearningRateWrittenAfterRecordingIsUsed) {
  auto& ctx = context();
  Model model = makeModel(ctx, {{9, 7}, {1, 3}}, 20);
  std::vector<std::vector<float>> grads;
  for (size_t i = 0; i < model.grads.size(); ++i) {
    grads.push_back(test::randomFloats(model.grads[i].numel(), 30 + i));
    model.grads[i].upload(grads.back());
  }
  AdamW opt(ctx, model.params, model.grads);
  opt.setStep(1, 1e-3f);
  rt::Stream s(ctx);
  opt.record(s);
  opt.setStep(1, 5e-2f);  // after recording, before the commands run
  s.submitAndWait();
  for (size_t i = 0; i < model.params.size(); ++i) {
    auto p_new = model.p[i], p_old = model.p[i], m = model.m[i], v = model.v[i], m2 = m, v2 = v;
    adamwReferenceStep(p_new, grads[i], m, v, 1, 5e-2, AdamWConfig{});
    adamwReferenceStep(p_old, grads[i], m2, v2, 1, 1e-3, AdamWConfig{});
    const auto got = model.params[i].download();
    test::expectClose(got, toFloat(p_new), 1e-5, 1e-6, "new learning rate");
    EXPECT_GT(test::toleranceRatio(got, toFloat(p_old), 1e-5, 1e-6), 10.0) << "the old rate must not be used";
  }
  EXPECT_EQ(opt.hyperParameters().download()[0], 5e-2f);
}

TEST_F(AdamWTest, FusedClippingScalesTheGradient) {
  auto& ctx = context();
  Model model = makeModel(ctx, {{20, 30}, {1, 30}}, 40);
  std::vector<std::vector<float>> grads;
  for (size_t i = 0; i < model.grads.size(); ++i) {
    grads.push_back(test::randomFloats(model.grads[i].numel(), 50 + i, -3.0f, 3.0f));  // norm ~ 42
    model.grads[i].upload(grads.back());
  }
  GradientClipper clip(ctx, model.grads, 1.0f);
  AdamW opt(ctx, model.params, model.grads, AdamWConfig{0.9f, 0.999f, 1e-3f, 0.01f});  // eps large: scale shows
  opt.setStep(1, 1e-2f);
  rt::Stream s(ctx);
  clip.recordNorm(s);
  opt.record(s, &clip.state());
  s.submitAndWait();
  auto scaled = grads;
  const ClipResult r = clipGradNormReference(scaled, 1.0);
  ASSERT_LT(r.factor, 0.1);
  for (size_t i = 0; i < model.params.size(); ++i) {
    adamwReferenceStep(model.p[i], grads[i], model.m[i], model.v[i], 1, 1e-2, AdamWConfig{0.9f, 0.999f, 1e-3f, 0.01f},
                       r.factor);
    test::expectClose(model.params[i].download(), toFloat(model.p[i]), 1e-5, 1e-6, "clipped update");
    EXPECT_EQ(model.grads[i].download(), grads[i]) << "fused clipping leaves the gradient tensors alone";
  }
}

TEST_F(AdamWTest, FewDispatchesForTheRegressionHead) {
  auto& ctx = context();
  std::vector<Shape> head;
  for (int layer = 0; layer < 10; ++layer) head.insert(head.end(), {{16, 8}, {1, 16}});  // 20 tensors
  Model model = makeModel(ctx, head, 60);
  AdamW device_choice(ctx, model.params, model.grads), eight(ctx, model.params, model.grads, AdamWConfig{}, 8);
  EXPECT_EQ(device_choice.dispatchesPerStep(), (20 + tensorsPerDispatch(ctx, 3) - 1) / tensorsPerDispatch(ctx, 3));
  EXPECT_EQ(eight.dispatchesPerStep(), 3u);
  rt::Stream s(ctx);
  eight.record(s);
  EXPECT_EQ(s.pendingDispatches(), 3u);
  s.submitAndWait();
  EXPECT_THROW(AdamW(ctx, model.params, model.grads, AdamWConfig{}, 4), Error);
}

TEST_F(AdamWTest, TensorOver65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65535ull * 64 + 5;  // one vec4 per row
  Model model = makeModel(ctx, {{rows, 1}}, 70);
  const auto g = test::randomFloats(rows, 71);
  model.grads[0].upload(g);
  AdamW opt(ctx, model.params, model.grads);
  opt.setStep(1, 1e-3f);
  rt::Stream s(ctx);
  opt.record(s);
  s.submitAndWait();
  adamwReferenceStep(model.p[0], g, model.m[0], model.v[0], 1, 1e-3, AdamWConfig{});
  test::expectClose(model.params[0].download(), toFloat(model.p[0]), 1e-5, 1e-6, "param");
}

TEST_F(AdamWTest, BadConfigurationIsAnError) {
  auto& ctx = context();
  Tensor w(ctx, "w", 2, 2), dw(ctx, "dw", 2, 3);
  EXPECT_THROW(AdamW(ctx, {w}, {dw}), Error);
  EXPECT_THROW(AdamW(ctx, {w}, {}), Error);
  EXPECT_THROW(validateAdamW(AdamWConfig{1.0f, 0.999f, 1e-8f, 0.01f}), InputError);
  EXPECT_THROW(validateAdamW(AdamWConfig{0.9f, 0.999f, 1e-8f, -1.0f}), InputError);
  AdamW opt(ctx, {w}, {w});
  EXPECT_THROW(opt.setStep(0, 1e-3f), InputError);
  EXPECT_THROW(opt.setStep(1, -1.0f), InputError);
}

}  // namespace
}  // namespace lightloc::ops
