// Linear forward against the double reference (with and without bias/ReLU, awkward shapes), its
// backward against finite differences (away from ReLU kinks), accumulation options, determinism.
#include "ops/nn/linear.h"

#include "base/error.h"
#include "ops/activation.h"
#include "ops/gemm.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class LinearTest : public GpuTest {
 protected:
  // y = linear(x) on the device.
  std::vector<float> forward(const std::vector<float>& hx, const std::vector<float>& hw, const std::vector<float>* hb,
                             uint64_t rows, uint64_t in, uint64_t out, bool relu) {
    auto& ctx = context();
    Tensor x = Tensor::fromHost(ctx, "x", rows, in, hx), w = Tensor::fromHost(ctx, "W", out, in, hw);
    Tensor b = hb ? Tensor::fromHost(ctx, "b", 1, out, *hb) : Tensor();
    Tensor y(ctx, "y", rows, out);
    rt::Stream s(ctx);
    linearForward(s, x, w, hb ? &b : nullptr, y, relu);
    s.submitAndWait();
    return y.download();
  }
};

TEST_F(LinearTest, ForwardMatchesReference) {
  struct Case {
    uint64_t rows, in, out;
  };
  for (const Case& c : {Case{0, 3, 4}, Case{1, 1, 1}, Case{37, 23, 19}, Case{9, 537, 25}, Case{130, 6, 5}}) {
    for (int variant = 0; variant < 3; ++variant) {
      const bool bias = variant != 0, relu = variant == 2;
      SCOPED_TRACE(std::to_string(c.rows) + "x" + std::to_string(c.in) + "->" + std::to_string(c.out) +
                   (bias ? " bias" : "") + (relu ? " relu" : ""));
      const auto hx = test::randomFloats(c.rows * c.in, 1), hw = test::randomFloats(c.out * c.in, 2);
      const auto hb = test::randomFloats(c.out, 3);
      const auto got = forward(hx, hw, bias ? &hb : nullptr, c.rows, c.in, c.out, relu);
      const auto want = linearReference(hx, hw, bias ? &hb : nullptr, c.rows, c.in, c.out, relu);
      test::expectClose(got, want, 1e-4, 1e-4 * std::sqrt(double(c.in)), "y");
    }
  }
}

TEST_F(LinearTest, BackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 5, in = 6, out = 7;
  const auto hx = test::randomFloats(rows * in, 11), hw = test::randomFloats(out * in, 12);
  const auto hb = test::randomFloats(out, 13), weights = test::randomFloats(rows * out, 14);
  for (bool relu : {false, true}) {
    SCOPED_TRACE(relu ? "relu" : "linear");
    // The loss as a function of one flattened parameter set: x | W | b.
    std::vector<float> params = hx;
    params.insert(params.end(), hw.begin(), hw.end());
    params.insert(params.end(), hb.begin(), hb.end());
    auto loss = [&](const std::vector<float>& p) {
      std::vector<float> px(p.begin(), p.begin() + rows * in), pw(p.begin() + rows * in, p.end() - out),
          pb(p.end() - out, p.end());
      return test::weightedSum(forward(px, pw, &pb, rows, in, out, relu), weights);
    };
    // Skip parameters whose perturbation would move a pre-activation across the ReLU kink.
    const double eps = 1e-2;
    const auto pre = linearReference(hx, hw, &hb, rows, in, out, false);
    double min_pre = INFINITY;
    for (float v : pre) min_pre = std::min(min_pre, std::abs(double(v)));
    std::vector<size_t> checked;
    for (size_t i = 0; i < params.size(); ++i) checked.push_back(i);
    if (relu && min_pre < 10 * eps) {
      // Rows with a near-kink output: their x and every W/b entry of that output are unsafe.
      checked.clear();
      for (size_t i = 0; i < rows * in; ++i) {
        bool safe = true;
        for (uint64_t o = 0; o < out; ++o) safe &= std::abs(pre[(i / in) * out + o]) > 10 * eps;
        if (safe) checked.push_back(i);
      }
      for (uint64_t o = 0; o < out; ++o) {
        bool safe = true;
        for (uint64_t r = 0; r < rows; ++r) safe &= std::abs(pre[r * out + o]) > 10 * eps;
        if (!safe) continue;
        for (uint64_t i = 0; i < in; ++i) checked.push_back(rows * in + o * in + i);
        checked.push_back(rows * in + out * in + o);
      }
      ASSERT_GT(checked.size(), params.size() / 4);
    }
    const auto numeric = test::numericGradient(loss, params, eps, checked);

    Tensor x = Tensor::fromHost(ctx, "x", rows, in, hx), w = Tensor::fromHost(ctx, "W", out, in, hw);
    Tensor b = Tensor::fromHost(ctx, "b", 1, out, hb), y(ctx, "y", rows, out);
    Tensor dy = Tensor::fromHost(ctx, "dy", rows, out, weights);
    Tensor dx(ctx, "dx", rows, in), dw(ctx, "dW", out, in), db(ctx, "db", 1, out);
    rt::Stream s(ctx);
    linearForward(s, x, w, &b, y, relu);
    if (relu) reluBackward(s, dy, y, dy);
    linearBackward(s, x, w, dy, {&dx, &dw, &db});
    s.submitAndWait();
    std::vector<float> analytic = dx.download();
    for (float v : dw.download()) analytic.push_back(v);
    for (float v : db.download()) analytic.push_back(v);
    size_t worst = 0;
    EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 2e-3, 2e-3, &worst, checked)) << "parameter " << worst;
  }
}

TEST_F(LinearTest, AccumulateOptionsAddOntoExistingGradients) {
  auto& ctx = context();
  const uint64_t rows = 33, in = 9, out = 5;
  const auto hx = test::randomFloats(rows * in, 1), hw = test::randomFloats(out * in, 2);
  const auto hdy = test::randomFloats(rows * out, 3), hdx0 = test::randomFloats(rows * in, 4);
  Tensor x = Tensor::fromHost(ctx, "x", rows, in, hx), w = Tensor::fromHost(ctx, "W", out, in, hw);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, out, hdy);
  Tensor dx = Tensor::fromHost(ctx, "dx", rows, in, hdx0), dw(ctx, "dW", out, in), db(ctx, "db", 1, out);
  rt::Stream s(ctx);
  linearBackward(s, x, w, dy, {nullptr, &dw, &db});
  linearBackward(s, x, w, dy, {&dx, &dw, &db, true, true});
  s.submitAndWait();
  std::vector<float> want_dx = hdx0, want_dw, want_db(out, 0.0f);
  gemmReference(Transpose::NN, rows, in, out, hdy, hw, want_dx, nullptr, false, true);
  gemmReference(Transpose::TN, out, in, rows, hdy, hx, want_dw);
  for (uint64_t r = 0; r < rows; ++r)
    for (uint64_t o = 0; o < out; ++o) want_db[o] += hdy[r * out + o];
  for (auto& v : want_dw) v *= 2.0f;
  for (auto& v : want_db) v *= 2.0f;
  test::expectClose(dx.download(), want_dx, 1e-4, 1e-4, "dx (residual accumulation)");
  test::expectClose(dw.download(), want_dw, 1e-4, 1e-4, "dW (twice)");
  test::expectClose(db.download(), want_db, 1e-4, 1e-4, "db (twice)");
}

TEST_F(LinearTest, DeterministicBitIdentical) {
  auto& ctx = context();
  const uint64_t rows = 300, in = 37, out = 29;
  const auto hx = test::randomFloats(rows * in, 1), hw = test::randomFloats(out * in, 2);
  const auto hdy = test::randomFloats(rows * out, 3);
  Tensor x = Tensor::fromHost(ctx, "x", rows, in, hx), w = Tensor::fromHost(ctx, "W", out, in, hw);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, out, hdy);
  std::vector<std::vector<float>> runs;
  for (int run = 0; run < 2; ++run) {
    Tensor dx(ctx, "dx", rows, in), dw(ctx, "dW", out, in), db(ctx, "db", 1, out);
    rt::Stream s(ctx);
    linearBackward(s, x, w, dy, {&dx, &dw, &db});
    s.submitAndWait();
    std::vector<float> all = dx.download();
    for (float v : dw.download()) all.push_back(v);
    for (float v : db.download()) all.push_back(v);
    runs.push_back(all);
  }
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * 4));
}

TEST_F(LinearTest, ShapeErrorsNameTheTensors) {
  auto& ctx = context();
  Tensor x(ctx, "features", 4, 3), w(ctx, "fc1.weight", 5, 2), y(ctx, "y", 4, 5);
  rt::Stream s(ctx);
  try {
    linearForward(s, x, w, nullptr, y);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fc1.weight"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("features"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::ops
