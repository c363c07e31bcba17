// Global gradient-norm clipping: norm 10 scaled to 1, norm 0.5 unchanged, many awkward tensors
// against the double reference, a tensor needing > 65,535 workgroups, determinism, bad max_norm.
#include "ops/grad_clip.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class GradClipTest : public GpuTest {};

using ClipShape = std::pair<uint64_t, uint64_t>;

struct Grads {
  std::vector<std::vector<float>> host;
  std::vector<Tensor> device;
};

// Random gradients of the given shapes, rescaled on the host so that their global norm is `norm`.
Grads makeGrads(rt::Context& ctx, const std::vector<ClipShape>& shapes, double norm, uint64_t seed) {
  Grads g;
  double sum = 0.0;
  for (size_t i = 0; i < shapes.size(); ++i) {
    g.host.push_back(test::randomFloats(shapes[i].first * shapes[i].second, seed + i));
    for (float x : g.host.back()) sum += double(x) * x;
  }
  const double k = sum > 0 ? norm / std::sqrt(sum) : 0.0;
  for (size_t i = 0; i < shapes.size(); ++i) {
    for (float& x : g.host[i]) x = static_cast<float>(x * k);
    g.device.push_back(Tensor::fromHost(ctx, "grad" + std::to_string(i), shapes[i].first, shapes[i].second, g.host[i]));
  }
  return g;
}

double globalNorm(const std::vector<Tensor>& grads) {
  double sum = 0.0;
  for (const Tensor& t : grads)
    for (float x : t.download()) sum += double(x) * x;
  return std::sqrt(sum);
}

const std::vector<ClipShape> kClipShapes = {
    {0, 3}, {1, 1},  {7, 5}, {1, 537}, {300, 513}, {3, 3},
    {1, 1}, {64, 2}, {5, 1}, {1, 100}, {257, 9}};  // 11 tensors: two norm dispatches

TEST_F(GradClipTest, NormTenIsScaledToOne) {
  auto& ctx = context();
  for (uint32_t slots : {1u, 8u}) {
    SCOPED_TRACE("tensors per dispatch " + std::to_string(slots));
    Grads g = makeGrads(ctx, kClipShapes, 10.0, 1);
    GradientClipper clip(ctx, g.device, 1.0f, slots);
    rt::Stream s(ctx);
    clip.recordNorm(s);
    clip.recordScale(s);
    s.submitAndWait();
    const auto state = clip.state().download();
    EXPECT_NEAR(state[0], 10.0, 1e-4);
    EXPECT_NEAR(state[1], 1.0 / (10.0 + 1e-6), 1e-7);
    EXPECT_NEAR(globalNorm(g.device), 1.0, 1e-5);
    auto want = g.host;
    clipGradNormReference(want, 1.0);
    for (size_t i = 0; i < want.size(); ++i) test::expectClose(g.device[i].download(), want[i], 1e-5, 1e-9, "scaled");
  }
}

TEST_F(GradClipTest, NormBelowMaxIsUnchanged) {
  auto& ctx = context();
  Grads g = makeGrads(ctx, kClipShapes, 0.5, 2);
  GradientClipper clip(ctx, g.device);
  rt::Stream s(ctx);
  clip.recordNorm(s);
  clip.recordScale(s);
  s.submitAndWait();
  EXPECT_NEAR(clip.state().download()[0], 0.5, 1e-6);
  EXPECT_EQ(clip.state().download()[1], 1.0f);
  for (size_t i = 0; i < g.host.size(); ++i) EXPECT_EQ(g.device[i].download(), g.host[i]);  // bit for bit
}

TEST_F(GradClipTest, NormMatchesReferenceAndIsDeterministic) {
  auto& ctx = context();
  Grads g = makeGrads(ctx, {{1000, 537}, {1, 537}, {537, 1074}, {33, 7}}, 37.5, 3);
  GradientClipper clip(ctx, g.device, 2.0f, 8);
  GradientClipper one_per_dispatch(ctx, g.device, 2.0f, 1);
  rt::Stream s(ctx);
  clip.recordNorm(s);
  s.submitAndWait();
  const auto first = clip.state().download();
  clip.recordNorm(s);
  one_per_dispatch.recordNorm(s);
  s.submitAndWait();
  const auto second = clip.state().download();
  EXPECT_EQ(0, std::memcmp(first.data(), second.data(), 8));
  // Same chunks and order whichever way the tensors are grouped into dispatches.
  EXPECT_EQ(one_per_dispatch.state().download(), first);
  auto want = g.host;
  const ClipResult r = clipGradNormReference(want, 2.0);
  EXPECT_NEAR(first[0], r.norm, 1e-5 * r.norm);
  EXPECT_NEAR(first[1], r.factor, 1e-5 * r.factor);
}

TEST_F(GradClipTest, NoGradientsGiveNormZero) {
  auto& ctx = context();
  GradientClipper clip(ctx, {});
  rt::Stream s(ctx);
  clip.recordNorm(s);
  clip.recordScale(s);
  s.submitAndWait();
  EXPECT_EQ(clip.state().download(), (std::vector<float>{0.0f, 1.0f}));
}

TEST_F(GradClipTest, TensorOver65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65535ull * 64 + 7;  // one vec4 per row: the scale pass needs > 65,535 groups
  Grads g = makeGrads(ctx, {{rows, 1}, {3, 2}}, 4.0, 4);
  GradientClipper clip(ctx, g.device);
  rt::Stream s(ctx);
  clip.recordNorm(s);
  clip.recordScale(s);
  s.submitAndWait();
  EXPECT_NEAR(clip.state().download()[0], 4.0, 1e-4);
  auto want = g.host;
  clipGradNormReference(want, 1.0);
  test::expectClose(g.device[0].download(), want[0], 1e-5, 1e-12, "large tensor");
  test::expectClose(g.device[1].download(), want[1], 1e-5, 1e-12, "small tensor");
}

TEST_F(GradClipTest, BadMaxNormIsAnInputError) {
  auto& ctx = context();
  EXPECT_THROW(GradientClipper(ctx, {}, 0.0f), InputError);
  EXPECT_THROW(GradientClipper(ctx, {}, -1.0f), InputError);
  Tensor ints(ctx, "labels", 1, 4, DType::I32);
  EXPECT_THROW(GradientClipper(ctx, {ints}), Error);
}

}  // namespace
}  // namespace lightloc::ops
