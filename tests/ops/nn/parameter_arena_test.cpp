// ParameterArena: packing a Sequential of Linear layers leaves its forward bit-identical, backward
// writes into the flat gradient, AdamW over the two flat tensors is bit-identical to AdamW over
// the per-parameter tensors, the flat clipping norm equals the per-tensor one within fp32 rounding,
// save/load still round-trips, and what cannot be packed safely is refused.
#include "ops/nn/parameter_arena.h"

#include "base/error.h"
#include "ops/adamw.h"
#include "ops/grad_clip.h"
#include "ops/nn/layers.h"
#include "ops/nn/module.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gmock/gmock.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

namespace lightloc::ops {
namespace {

using test::GpuTest;
using ::testing::HasSubstr;

// 5 -> 7 (ReLU) -> 9 (ReLU) -> 3: odd widths, so rows have padding and regions have gaps.
std::unique_ptr<Sequential> makeNet(rt::Context& ctx, uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto net = std::make_unique<Sequential>();
  net->add(std::make_unique<LinearLayer>(ctx, "fc1", 5, 7, true, rng));
  net->add(std::make_unique<LinearLayer>(ctx, "fc2", 7, 9, true, rng));
  net->add(std::make_unique<LinearLayer>(ctx, "fc3", 9, 3, false, rng));
  return net;
}

std::vector<std::vector<float>> values(Module& m) {
  std::vector<std::vector<float>> out;
  for (Parameter* p : parameters(m)) out.push_back(p->value.download());
  return out;
}

std::vector<std::vector<float>> grads(Module& m) {
  std::vector<std::vector<float>> out;
  for (Parameter* p : parameters(m)) out.push_back(p->grad.download());
  return out;
}

bool bitEqual(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * 4) == 0;
}

// Records forward and backward of `net` on x with output gradient dy and submits.
void forwardBackward(rt::Context& ctx, Module& net, const Tensor& x, const Tensor& dy) {
  rt::Stream s(ctx);
  net.forward(s, x, {true, nullptr});
  net.backward(s, dy, {false, false});
  s.submitAndWait();
}

// The flat tensor `flat` restricted to region i of `arena` with parameter i's shape, unpadded.
std::vector<float> region(const ParameterArena& arena, const std::vector<float>& flat, size_t i, const Tensor& shape) {
  std::vector<float> out;
  for (uint64_t r = 0; r < shape.rows(); ++r) {
    const float* row = &flat[arena.offset(i) + r * shape.stride()];
    out.insert(out.end(), row, row + shape.cols());
  }
  return out;
}

class ParameterArenaTest : public GpuTest {};

TEST_F(ParameterArenaTest, ForwardIsUnchangedAndBackwardWritesTheFlatGradient) {
  auto& ctx = context();
  auto net = makeNet(ctx, 1);
  Tensor x = Tensor::fromHost(ctx, "x", 11, 5, test::randomFloats(11 * 5, 2));
  Tensor dy = Tensor::fromHost(ctx, "dy", 11, 3, test::randomFloats(11 * 3, 3));
  rt::Stream s(ctx);
  const Tensor& y = net->forward(s, x, {false, nullptr});
  s.submitAndWait();
  const std::vector<float> before = y.download();
  const auto old_values = values(*net);

  ParameterArena arena(ctx, parameters(*net), "arena");
  EXPECT_EQ(arena.parameterCount(), 6u);
  EXPECT_EQ(arena.values().rows(), 1u);
  // Regions of 64 floats except fc2.weight: 9 rows padded to 8 = 72 floats take two.
  const std::vector<uint64_t> offsets{0, 64, 128, 256, 320, 384};
  EXPECT_EQ(arena.values().cols(), 448u);
  EXPECT_EQ(arena.grads().cols(), 448u);
  EXPECT_EQ(values(*net), old_values);
  const std::vector<float> flat_values = arena.values().download();
  for (size_t i = 0; i < arena.parameterCount(); ++i) {
    EXPECT_EQ(arena.offset(i), offsets[i]);
    EXPECT_TRUE(bitEqual(region(arena, flat_values, i, parameters(*net)[i]->value), old_values[i])) << i;
  }
  const Tensor& y2 = net->forward(s, x, {false, nullptr});
  s.submitAndWait();
  EXPECT_TRUE(bitEqual(y2.download(), before));

  // Backward of the packed net: the gradients land in the flat tensor and equal an unpacked twin's.
  auto twin = makeNet(ctx, 1);
  forwardBackward(ctx, *net, x, dy);
  forwardBackward(ctx, *twin, x, dy);
  const std::vector<float> flat_grads = arena.grads().download();
  const auto want = grads(*twin);
  double sum = 0.0;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_TRUE(bitEqual(region(arena, flat_grads, i, parameters(*net)[i]->grad), want[i])) << "parameter " << i;
    for (float g : want[i]) sum += std::abs(g);
  }
  EXPECT_GT(sum, 0.0);
  // Everything outside the parameters (row padding, gaps between regions) is still zero.
  double flat_sum = 0.0;
  for (float g : flat_grads) flat_sum += std::abs(g);
  EXPECT_EQ(flat_sum, sum);
}

// Bit for bit: AdamW is elementwise and runs the same shader (adamw1 or adamw8 each applying the
// same per-element update) on the same floats whether they sit in 6 tensors or one, and the
// forward/backward kernels see identical inputs, so not even one ulp may differ.
TEST_F(ParameterArenaTest, FlatAdamWMatchesPerTensorAdamWBitForBit) {
  auto& ctx = context();
  auto flat_net = makeNet(ctx, 7), split_net = makeNet(ctx, 7);
  ParameterArena arena(ctx, parameters(*flat_net), "arena");
  std::vector<Tensor> split_values, split_grads;
  for (Parameter* p : parameters(*split_net)) {
    split_values.push_back(p->value);
    split_grads.push_back(p->grad);
  }
  AdamW flat(ctx, {arena.values()}, {arena.grads()});
  AdamW split(ctx, split_values, split_grads);
  EXPECT_EQ(flat.dispatchesPerStep(), 1u);
  Tensor x = Tensor::fromHost(ctx, "x", 13, 5, test::randomFloats(13 * 5, 8));
  Tensor dy = Tensor::fromHost(ctx, "dy", 13, 3, test::randomFloats(13 * 3, 9));
  for (uint64_t step = 1; step <= 3; ++step) {
    forwardBackward(ctx, *flat_net, x, dy);
    forwardBackward(ctx, *split_net, x, dy);
    flat.setStep(step, 0.01f);
    split.setStep(step, 0.01f);
    rt::Stream s(ctx);
    flat.record(s);
    EXPECT_EQ(s.pendingDispatches(), 1u);
    split.record(s);
    s.submitAndWait();
  }
  const auto got = values(*flat_net), want = values(*split_net), initial = values(*makeNet(ctx, 7));
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_TRUE(bitEqual(got[i], want[i])) << "parameter " << i;
    EXPECT_FALSE(bitEqual(got[i], initial[i])) << "parameter " << i << " was not updated";
  }
  // The arena's gaps and padding stayed zero through the updates (zero gradient, zero moments).
  const std::vector<float> flat_values = arena.values().download();
  double inside = 0.0, total = 0.0;
  for (const auto& v : got)
    for (float f : v) inside += std::abs(f);
  for (float f : flat_values) total += std::abs(f);
  EXPECT_EQ(total, inside);
}

// The flat norm sums the same squares in another order (other chunks and partials). Each is an
// fp32 sum of non-negative terms along chains of at most L = chunk (64 vec4s) + 4 lanes +
// partials (< 64 here) additions, so each is within (L - 1) * 2^-24 < 1e-5 of the exact sum; the
// norms (square roots) therefore differ by less than 1e-5 relative.
TEST_F(ParameterArenaTest, FlatClippingNormMatchesPerTensorNorm) {
  auto& ctx = context();
  auto net = makeNet(ctx, 4);
  Tensor x = Tensor::fromHost(ctx, "x", 17, 5, test::randomFloats(17 * 5, 5));
  Tensor dy = Tensor::fromHost(ctx, "dy", 17, 3, test::randomFloats(17 * 3, 6, -30.0f, 30.0f));
  ParameterArena arena(ctx, parameters(*net), "arena");
  forwardBackward(ctx, *net, x, dy);
  std::vector<Tensor> split_grads;
  for (Parameter* p : parameters(*net)) split_grads.push_back(p->grad);
  GradientClipper flat(ctx, {arena.grads()}, 1.0f), split(ctx, split_grads, 1.0f);
  rt::Stream s(ctx);
  flat.recordNorm(s);
  EXPECT_EQ(s.pendingDispatches(), 2u);  // one norm pass and the finish, on every device
  split.recordNorm(s);
  s.submitAndWait();
  auto host = grads(*net);
  const ClipResult want = clipGradNormReference(host, 1.0);
  const auto f = flat.state().download(), p = split.state().download();
  EXPECT_GT(want.norm, 1.0);  // the clip really scales
  EXPECT_NEAR(f[0], p[0], 1e-5 * p[0]);
  EXPECT_NEAR(f[0], want.norm, 1e-5 * want.norm);
  EXPECT_NEAR(f[1], p[1], 1e-5 * p[1]);
}

TEST_F(ParameterArenaTest, SaveLoadRoundTripsThroughTheViews) {
  auto& ctx = context();
  const auto path = test::makeTempDir() / "net.llt";
  auto saved = makeNet(ctx, 1);
  ParameterArena saved_arena(ctx, parameters(*saved), "saved");
  saveModule(path, *saved, {{"k", 1}});
  // Saved from views, loadable into an unpacked module ...
  auto plain = makeNet(ctx, 2);
  loadModule(path, *plain);
  EXPECT_EQ(values(*plain), values(*saved));
  // ... and loaded through views into a packed one, whose flat tensor then holds the file's weights.
  auto packed = makeNet(ctx, 3);
  ParameterArena arena(ctx, parameters(*packed), "packed");
  EXPECT_EQ(loadModule(path, *packed).at("k"), 1);
  const auto want = values(*saved);
  EXPECT_EQ(values(*packed), want);
  const std::vector<float> flat = arena.values().download();
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_TRUE(bitEqual(region(arena, flat, i, parameters(*packed)[i]->value), want[i])) << i;
  }
}

TEST_F(ParameterArenaTest, RepackingKeepsValuesAndSharedParametersAreRefused) {
  auto& ctx = context();
  // A module packed before may be packed again (e.g. a second trainer on the same head).
  auto net = makeNet(ctx, 5);
  const auto initial = values(*net);
  { ParameterArena first(ctx, parameters(*net), "first"); }
  ParameterArena second(ctx, parameters(*net), "second");
  EXPECT_EQ(values(*net), initial);
  EXPECT_EQ(parameters(*net)[0]->value.name(), "second.values");

  // BatchNormLayer's gamma/beta share memory with its BatchNorm1d.
  BatchNormLayer bn(ctx, "norm1", 8, false);
  try {
    ParameterArena bad(ctx, parameters(bn), "bn");
    ADD_FAILURE() << "a BatchNormLayer was packed";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("'norm1.weight'"));
    EXPECT_THAT(e.what(), HasSubstr("BatchNormLayer"));
  }
  // An optimizer built before packing would keep updating the old tensors.
  auto early = makeNet(ctx, 6);
  std::vector<Tensor> v, g;
  for (Parameter* p : parameters(*early)) {
    v.push_back(p->value);
    g.push_back(p->grad);
  }
  AdamW optimizer(ctx, v, g);
  EXPECT_THROW(ParameterArena(ctx, parameters(*early), "early"), Error);

  auto other = makeNet(ctx, 7);
  std::vector<Parameter*> twice = parameters(*other);
  twice.push_back(twice[0]);
  EXPECT_THROW(ParameterArena(ctx, twice, "twice"), Error);
  EXPECT_THROW(ParameterArena(ctx, {}, "empty"), Error);
  EXPECT_THROW(ParameterArena(ctx, {nullptr}, "null"), Error);
}

}  // namespace
}  // namespace lightloc::ops
