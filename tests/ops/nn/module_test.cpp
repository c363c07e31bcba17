// The module layer: save/load round trip (bit exact) and refusal of mis-shaped, incomplete or
// foreign files; Sequential and ResidualBlock backward against central finite differences;
// gradient accumulation and zeroGrad; PyTorch's default Linear init bounds.
#include "ops/nn/module.h"

#include "base/error.h"
#include "ops/nn/layers.h"
#include "ops/nn/linear.h"
#include "ops/philox.h"
#include "ops/tensor/tensor_file.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <gmock/gmock.h>

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;
using ::testing::HasSubstr;

// Linear -> BatchNorm(ReLU) -> Dropout -> Linear: every kind of saved tensor.
std::unique_ptr<Sequential> makeMixedNet(rt::Context& ctx, uint64_t hidden, uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto net = std::make_unique<Sequential>();
  net->add(std::make_unique<LinearLayer>(ctx, "conv1", 5, hidden, false, rng));
  net->add(std::make_unique<BatchNormLayer>(ctx, "norm1", hidden, true));
  net->add(std::make_unique<DropoutLayer>(ctx, "dp1", 0.5f, 1));
  net->add(std::make_unique<LinearLayer>(ctx, "conv2", hidden, 3, false, rng));
  return net;
}

// Every saved tensor of a module, downloaded, by name.
std::vector<NamedTensor> snapshot(Module& m) {
  std::vector<NamedTensor> out;
  for (Parameter* p : parameters(m)) out.push_back(toHost(p->value, p->name));
  std::vector<ModuleBuffer> buffers;
  m.collectBuffers(buffers);
  for (const ModuleBuffer& b : buffers) out.push_back(toHost(*b.value, b.name));
  return out;
}

class ModuleTest : public GpuTest {};

TEST_F(ModuleTest, ParameterNamesAndCount) {
  auto net = makeMixedNet(context(), 7, 1);
  std::vector<std::string> names;
  for (Parameter* p : parameters(*net)) names.push_back(p->name);
  EXPECT_EQ(names, (std::vector<std::string>{"conv1.weight", "conv1.bias", "norm1.weight", "norm1.bias", "conv2.weight",
                                             "conv2.bias"}));
  EXPECT_EQ(parameterCount(*net), 5u * 7 + 7 + 7 + 7 + 7 * 3 + 3);
  std::vector<ModuleBuffer> buffers;
  net->collectBuffers(buffers);
  ASSERT_EQ(buffers.size(), 2u);
  EXPECT_EQ(buffers[0].name, "norm1.running_mean");
  EXPECT_EQ(buffers[1].name, "norm1.running_var");
}

TEST_F(ModuleTest, LinearInitFollowsPyTorchBoundsAndSeed) {
  std::mt19937_64 a(42), b(42), c(43);
  LinearLayer la(context(), "l", 16, 9, false, a), lb(context(), "l", 16, 9, false, b),
      lc(context(), "l", 16, 9, false, c);
  const auto wa = la.weight().value.download(), wb = lb.weight().value.download(), wc = lc.weight().value.download();
  EXPECT_EQ(wa, wb);
  EXPECT_NE(wa, wc);
  double max_abs = 0.0;
  for (float v : wa) max_abs = std::max(max_abs, std::abs(double(v)));
  for (float v : la.bias().value.download()) max_abs = std::max(max_abs, std::abs(double(v)));
  EXPECT_LE(max_abs, 0.25);  // 1 / sqrt(16)
  EXPECT_GT(max_abs, 0.2);   // and actually spread over the range
}

TEST_F(ModuleTest, SaveLoadRoundTripIsBitExact) {
  auto& ctx = context();
  auto net = makeMixedNet(ctx, 7, 1);
  // A training forward moves the running statistics away from their initial values.
  Tensor key = makePhiloxKey(ctx, "key", 5, 0);
  Tensor x = Tensor::fromHost(ctx, "x", 9, 5, test::randomFloats(9 * 5, 3));
  rt::Stream s(ctx);
  net->forward(s, x, {true, &key});
  s.submitAndWait();
  const auto path = test::makeTempDir() / "net.llt";
  saveModule(path, *net, {{"classes", 3}});

  auto other = makeMixedNet(ctx, 7, 2);
  const auto meta = loadModule(path, *other);
  EXPECT_EQ(meta.at("classes"), 3);
  const auto want = snapshot(*net), got = snapshot(*other);
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) {
    SCOPED_TRACE(want[i].name);
    EXPECT_EQ(got[i].name, want[i].name);
    ASSERT_EQ(got[i].data.size(), want[i].data.size());
    EXPECT_EQ(std::memcmp(got[i].data.data(), want[i].data.data(), want[i].data.size()), 0);
  }
  // Biases and BatchNorm vectors are stored 1-D, as in a PyTorch state dict.
  const TensorFile file = readTensorFile(path);
  EXPECT_EQ(file.get("conv1.bias").shape, (std::vector<uint64_t>{7}));
  EXPECT_EQ(file.get("conv1.weight").shape, (std::vector<uint64_t>{7, 5}));
  EXPECT_EQ(file.get("norm1.running_var").shape, (std::vector<uint64_t>{7}));
}

TEST_F(ModuleTest, LoadRefusesMisShapedMissingAndForeignTensors) {
  auto& ctx = context();
  const auto dir = test::makeTempDir();
  auto net = makeMixedNet(ctx, 7, 1);
  saveModule(dir / "net.llt", *net);

  auto wider = makeMixedNet(ctx, 8, 1);
  const auto before = snapshot(*wider);
  try {
    loadModule(dir / "net.llt", *wider);
    FAIL() << "a mis-shaped file was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("net.llt"));
    EXPECT_THAT(e.what(), HasSubstr("conv1.weight"));
    EXPECT_THAT(e.what(), HasSubstr("[8, 5]"));
  }
  // Nothing was uploaded from the refused file.
  const auto after = snapshot(*wider);
  for (size_t i = 0; i < before.size(); ++i) EXPECT_EQ(after[i].data, before[i].data) << before[i].name;

  TensorFile file = readTensorFile(dir / "net.llt");
  file.tensors.erase(file.tensors.begin() + 1);  // conv1.bias
  writeTensorFile(dir / "missing.llt", file);
  try {
    loadModule(dir / "missing.llt", *net);
    FAIL() << "a file without conv1.bias was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.llt"));
    EXPECT_THAT(e.what(), HasSubstr("conv1.bias"));
  }

  file = readTensorFile(dir / "net.llt");
  file.tensors.push_back(makeNamedTensor("conv9.weight", {1, 1}, {0.0f}));
  writeTensorFile(dir / "foreign.llt", file);
  try {
    loadModule(dir / "foreign.llt", *net);
    FAIL() << "a file with an unknown tensor was accepted";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr("conv9.weight"));
  }
}

// Residual block (C=3, H=5), then Linear 3->4 with ReLU and Linear 4->2.
struct TinyNet {
  std::unique_ptr<Sequential> net;
  ResidualBlock* block = nullptr;
};

TinyNet makeTinyNet(rt::Context& ctx, uint64_t seed) {
  std::mt19937_64 rng(seed);
  TinyNet t{std::make_unique<Sequential>()};
  t.block = &t.net->add(std::make_unique<ResidualBlock>(ctx, std::array<std::string, 3>{"a", "b", "c"}, 3, 5, rng));
  t.net->add(std::make_unique<LinearLayer>(ctx, "fc1", 3, 4, true, rng));
  t.net->add(std::make_unique<LinearLayer>(ctx, "fc2", 4, 2, false, rng));
  return t;
}

// Smallest |pre-activation| of any ReLU of TinyNet on x, computed on the host.
double reluMargin(Module& net, const std::vector<float>& x, uint64_t rows) {
  std::vector<std::vector<float>> p;
  for (Parameter* q : parameters(net)) p.push_back(q->value.download());
  double margin = INFINITY;
  auto layer = [&](const std::vector<float>& in, size_t i, uint64_t n_in, uint64_t n_out) {
    auto pre = linearReference(in, p[2 * i], &p[2 * i + 1], rows, n_in, n_out, false);
    for (float& v : pre) {
      margin = std::min(margin, std::abs(double(v)));
      v = std::max(v, 0.0f);
    }
    return pre;
  };
  const auto a = layer(layer(layer(x, 0, 3, 3), 1, 3, 5), 2, 5, 3);
  std::vector<float> res(x.size());
  for (size_t i = 0; i < x.size(); ++i) res[i] = x[i] + a[i];
  layer(res, 3, 3, 4);
  return margin;
}

TEST_F(ModuleTest, SequentialAndResidualBackwardMatchFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 4;
  const double eps = 1e-3;
  // The first seed whose ReLU inputs all lie well away from the kink, where central differences
  // are exact up to rounding (a perturbation of eps moves a pre-activation by far less than 0.01).
  TinyNet t;
  std::vector<float> hx;
  for (uint64_t seed = 1;; ++seed) {
    ASSERT_LT(seed, 200u) << "no seed keeps the ReLU inputs away from the kink";
    t = makeTinyNet(ctx, seed);
    hx = test::randomFloats(rows * 3, 100 + seed);
    if (reluMargin(*t.net, hx, rows) > 0.01) break;
  }
  const auto weights = test::randomFloats(rows * 2, 7);
  std::vector<Parameter*> params = parameters(*t.net);
  Tensor x = Tensor::fromHost(ctx, "x", rows, 3, hx), dy = Tensor::fromHost(ctx, "dy", rows, 2, weights);

  // Analytic gradients: dL/dy = weights.
  rt::Stream s(ctx);
  t.net->forward(s, x, {true, nullptr});
  const Tensor* dx = t.net->backward(s, dy, {});
  s.submitAndWait();
  ASSERT_NE(dx, nullptr);
  std::vector<std::vector<float>> analytic{dx->download()};
  for (Parameter* p : params) analytic.push_back(p->grad.download());

  // Numeric gradients of the same loss with respect to x and to every parameter.
  std::vector<std::vector<float>> values{hx};
  for (Parameter* p : params) values.push_back(p->value.download());
  for (size_t which = 0; which < values.size(); ++which) {
    SCOPED_TRACE(which == 0 ? std::string("x") : params[which - 1]->name);
    Tensor& target = which == 0 ? x : params[which - 1]->value;
    auto loss = [&](const std::vector<float>& v) {
      target.upload(v);
      rt::Stream fs(ctx);
      const Tensor& y = t.net->forward(fs, x, {true, nullptr});
      fs.submitAndWait();
      return test::weightedSum(y.download(), weights);
    };
    const auto numeric = test::numericGradient(loss, values[which], eps);
    target.upload(values[which]);
    size_t worst = 0;
    EXPECT_TRUE(test::gradientsMatch(analytic[which], numeric, 2e-2, 2e-3, &worst))
        << "element " << worst << ": analytic " << analytic[which][worst] << " numeric " << numeric[worst];
  }
}

// fuseReluBackward moves fc1's ReLU backward into fc2's dX GEMM: the same gradients bit for bit
// (the mask multiplies by exactly 0 or 1 either way), one dispatch fewer.
TEST_F(ModuleTest, FusedReluBackwardMatchesTheSeparatePass) {
  auto& ctx = context();
  const uint64_t rows = 37;
  const auto hx = test::randomFloats(rows * 3, 5), hdy = test::randomFloats(rows * 2, 6);
  std::vector<std::vector<float>> grads[2];
  size_t dispatches[2] = {0, 0};
  for (int fused = 0; fused < 2; ++fused) {
    TinyNet t = makeTinyNet(ctx, 3);
    auto& fc1 = dynamic_cast<LinearLayer&>(t.net->child(1));
    auto& fc2 = dynamic_cast<LinearLayer&>(t.net->child(2));
    if (fused) fuseReluBackward(fc1, fc2);
    EXPECT_EQ(fc1.gradientArrivesMasked(), fused == 1);
    Tensor x = Tensor::fromHost(ctx, "x", rows, 3, hx), dy = Tensor::fromHost(ctx, "dy", rows, 2, hdy);
    rt::Stream s(ctx);
    t.net->forward(s, x, {true, nullptr});
    const size_t before = s.pendingDispatches();
    const Tensor* dx = t.net->backward(s, dy, {});
    dispatches[fused] = s.pendingDispatches() - before;
    s.submitAndWait();
    grads[fused].push_back(dx->download());
    for (Parameter* p : parameters(*t.net)) grads[fused].push_back(p->grad.download());
  }
  EXPECT_EQ(dispatches[1] + 1, dispatches[0]);
  ASSERT_EQ(grads[0].size(), grads[1].size());
  for (size_t i = 0; i < grads[0].size(); ++i) EXPECT_EQ(grads[0][i], grads[1][i]) << "gradient " << i;
  std::mt19937_64 rng(1);
  LinearLayer plain(ctx, "plain", 3, 4, false, rng), other(ctx, "other", 5, 2, false, rng);
  EXPECT_THROW(fuseReluBackward(plain, other), Error);  // no ReLU (and 4 -> 5 does not chain)
}

TEST_F(ModuleTest, AccumulateParamsAddsAndZeroGradClears) {
  auto& ctx = context();
  TinyNet t = makeTinyNet(ctx, 3);
  Tensor x = Tensor::fromHost(ctx, "x", 6, 3, test::randomFloats(18, 1));
  Tensor dy = Tensor::fromHost(ctx, "dy", 6, 2, test::randomFloats(12, 2));
  rt::Stream s(ctx);
  t.net->forward(s, x, {true, nullptr});
  EXPECT_EQ(t.net->backward(s, dy, {false, false}), nullptr);
  s.submitAndWait();
  std::vector<std::vector<float>> once;
  for (Parameter* p : parameters(*t.net)) once.push_back(p->grad.download());
  t.net->forward(s, x, {true, nullptr});
  t.net->backward(s, dy, {false, true});
  s.submitAndWait();
  size_t i = 0;
  for (Parameter* p : parameters(*t.net)) {
    std::vector<float> twice = once[i++];
    for (float& v : twice) v *= 2.0f;
    test::expectClose(p->grad.download(), twice, 1e-5, 1e-6, p->name.c_str());
  }
  zeroGrad(s, *t.net);
  s.submitAndWait();
  for (Parameter* p : parameters(*t.net)) {
    for (float v : p->grad.download()) ASSERT_EQ(v, 0.0f) << p->name;
  }
}

TEST_F(ModuleTest, BackwardBeforeForwardAndWrongWidthsAreRefused) {
  auto& ctx = context();
  TinyNet t = makeTinyNet(ctx, 1);
  Tensor dy(ctx, "dy", 2, 2), x(ctx, "x", 2, 4);
  rt::Stream s(ctx);
  EXPECT_THROW(t.net->backward(s, dy, {}), Error);
  try {
    t.net->forward(s, x, {});
    FAIL() << "a 4-column input was accepted by a 3-channel block";
  } catch (const Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("a: input has 4 columns, expected 3"));
  }
  EXPECT_THROW(Sequential().forward(s, x, {}), Error);
}

}  // namespace
}  // namespace lightloc::ops
