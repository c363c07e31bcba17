// BatchNorm1d: training/inference forward and running statistics against the double reference
// over several steps, backward against the reference and finite differences, determinism of the
// statistics over 65,536 rows, folding into a Linear, large grids, errors.
#include "ops/batchnorm.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/nn/linear.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class BatchNormTest : public GpuTest {
 protected:
  // A layer with random parameters and running statistics, on the host and the device.
  std::pair<BatchNorm1d, BatchNormHost> randomLayer(uint64_t cols, uint64_t seed) {
    BatchNormHost host;
    host.gamma = test::randomFloats(cols, seed, 0.5f, 1.5f);
    host.beta = test::randomFloats(cols, seed + 1);
    host.running_mean = test::randomFloats(cols, seed + 2);
    host.running_var = test::randomFloats(cols, seed + 3, 0.5f, 2.0f);
    auto& ctx = context();
    BatchNorm1d bn = BatchNorm1d::create(ctx, "bn", cols);
    bn.gamma.upload(host.gamma);
    bn.beta.upload(host.beta);
    bn.running_mean.upload(host.running_mean);
    bn.running_var.upload(host.running_var);
    return {std::move(bn), host};
  }
};

TEST_F(BatchNormTest, TrainForwardAndRunningStatsMatchReferenceOverSteps) {
  auto& ctx = context();
  for (auto [rows, cols] : {std::pair<uint64_t, uint64_t>{2, 1}, {7, 13}, {300, 5}, {600, 512}}) {
    for (bool relu : {false, true}) {
      SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols) + (relu ? " relu" : ""));
      auto [bn, host] = randomLayer(cols, 10 + cols);
      BatchNormSaved saved;
      for (uint64_t step = 0; step < 3; ++step) {
        // Shifted, scaled features, as after a Linear.
        const auto hx = test::randomFloats(rows * cols, 100 * step + rows, -3.0f, 5.0f);
        Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
        rt::Stream s(ctx);
        batchNormTrainForward(s, bn, x, y, saved, relu);
        s.submitAndWait();
        const auto want = batchNormTrainReference(hx, rows, cols, host, relu);
        test::expectClose(y.download(), want, 1e-4, 1e-4, "y");
        test::expectClose(bn.running_mean.download(), host.running_mean, 1e-5, 1e-5, "running mean");
        test::expectClose(bn.running_var.download(), host.running_var, 1e-5, 1e-5, "running var");
      }
      const auto hx = test::randomFloats(rows * cols, 7, -3.0f, 5.0f);
      Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
      rt::Stream s(ctx);
      batchNormInferForward(s, bn, x, y, relu);
      s.submitAndWait();
      test::expectClose(y.download(), batchNormInferReference(hx, rows, cols, host, relu), 1e-4, 1e-4, "inference");
    }
  }
}

TEST_F(BatchNormTest, RunningVarianceIsUnbiasedAsPyTorch) {
  auto& ctx = context();
  // One feature, rows {0, 2}: batch mean 1, biased var 1, unbiased var 2.
  BatchNorm1d bn = BatchNorm1d::create(ctx, "bn", 1);
  Tensor x = Tensor::fromHost(ctx, "x", 2, 1, std::vector<float>{0.0f, 2.0f}), y(ctx, "y", 2, 1);
  BatchNormSaved saved;
  rt::Stream s(ctx);
  batchNormTrainForward(s, bn, x, y, saved);
  s.submitAndWait();
  EXPECT_FLOAT_EQ(bn.running_mean.download()[0], 0.1f);        // 0.9 * 0 + 0.1 * 1
  EXPECT_FLOAT_EQ(bn.running_var.download()[0], 0.9f + 0.2f);  // 0.9 * 1 + 0.1 * 2
  const auto out = y.download();
  EXPECT_NEAR(out[0], -1.0 / std::sqrt(1.0 + 1e-5), 1e-6);  // normalised with the biased variance
  EXPECT_NEAR(out[1], 1.0 / std::sqrt(1.0 + 1e-5), 1e-6);
}

TEST_F(BatchNormTest, BackwardMatchesReferenceAndAccumulates) {
  auto& ctx = context();
  const uint64_t rows = 300, cols = 7;
  auto [bn, host] = randomLayer(cols, 3);
  const auto hx = test::randomFloats(rows * cols, 4, -2.0f, 3.0f), hdy = test::randomFloats(rows * cols, 5);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, hdy), dx(ctx, "dx", rows, cols);
  Tensor dgamma(ctx, "dgamma", 1, cols), dbeta(ctx, "dbeta", 1, cols);
  BatchNormSaved saved;
  rt::Stream s(ctx);
  batchNormTrainForward(s, bn, x, y, saved);
  batchNormBackward(s, bn, x, saved, dy, {&dx, &dgamma, &dbeta});
  batchNormBackward(s, bn, x, saved, dy, {nullptr, &dgamma, &dbeta, true});
  s.submitAndWait();
  const auto want = batchNormBackwardReference(hx, hdy, rows, cols, host);
  test::expectClose(dx.download(), want.input, 1e-3, 1e-5, "dx");
  std::vector<float> twice_gamma = want.gamma, twice_beta = want.beta;
  for (auto& v : twice_gamma) v *= 2.0f;
  for (auto& v : twice_beta) v *= 2.0f;
  test::expectClose(dgamma.download(), twice_gamma, 1e-4, 1e-4, "dgamma (accumulated twice)");
  test::expectClose(dbeta.download(), twice_beta, 1e-4, 1e-4, "dbeta (accumulated twice)");
}

TEST_F(BatchNormTest, BackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 5, cols = 3;
  auto [bn, host] = randomLayer(cols, 8);
  const auto hx = test::randomFloats(rows * cols, 9, -2.0f, 2.0f), w = test::randomFloats(rows * cols, 10);
  std::vector<float> params = hx;  // x | gamma | beta
  params.insert(params.end(), host.gamma.begin(), host.gamma.end());
  params.insert(params.end(), host.beta.begin(), host.beta.end());
  auto loss = [&](const std::vector<float>& p) {
    bn.gamma.upload(std::vector<float>(p.begin() + rows * cols, p.end() - cols));
    bn.beta.upload(std::vector<float>(p.end() - cols, p.end()));
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, std::vector<float>(p.begin(), p.begin() + rows * cols));
    Tensor y(ctx, "y", rows, cols);
    BatchNormSaved saved;
    rt::Stream s(ctx);
    batchNormTrainForward(s, bn, x, y, saved);
    s.submitAndWait();
    return test::weightedSum(y.download(), w);
  };
  const auto numeric = test::numericGradient(loss, params, 1e-2);
  bn.gamma.upload(host.gamma);
  bn.beta.upload(host.beta);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), y(ctx, "y", rows, cols);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, w), dx(ctx, "dx", rows, cols);
  Tensor dgamma(ctx, "dgamma", 1, cols), dbeta(ctx, "dbeta", 1, cols);
  BatchNormSaved saved;
  rt::Stream s(ctx);
  batchNormTrainForward(s, bn, x, y, saved);
  batchNormBackward(s, bn, x, saved, dy, {&dx, &dgamma, &dbeta});
  s.submitAndWait();
  std::vector<float> analytic = dx.download();
  for (float v : dgamma.download()) analytic.push_back(v);
  for (float v : dbeta.download()) analytic.push_back(v);
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 1e-2, 2e-3, &worst)) << "parameter " << worst;
}

TEST_F(BatchNormTest, StatisticsOver65536RowsAreDeterministic) {
  auto& ctx = context();
  const uint64_t rows = 65536, cols = 9;
  const auto hx = test::randomFloats(rows * cols, 21, 1.0f, 3.0f);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx);
  std::vector<std::vector<float>> runs;
  BatchNormHost host;
  for (int run = 0; run < 2; ++run) {
    auto layer = randomLayer(cols, 30);
    host = layer.second;
    Tensor y(ctx, "y", rows, cols), dx(ctx, "dx", rows, cols), dgamma(ctx, "dgamma", 1, cols);
    BatchNormSaved saved;
    rt::Stream s(ctx);
    batchNormTrainForward(s, layer.first, x, y, saved);
    batchNormBackward(s, layer.first, x, saved, x, {&dx, &dgamma, nullptr});
    s.submitAndWait();
    std::vector<float> all = saved.stats.download();
    for (float v : layer.first.running_var.download()) all.push_back(v);
    for (float v : dgamma.download()) all.push_back(v);
    for (float v : y.download()) all.push_back(v);
    runs.push_back(all);
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * 4));
  batchNormTrainReference(hx, rows, cols, host);
  const std::vector<float> got_var(runs[0].begin() + 4 * cols, runs[0].begin() + 5 * cols);
  test::expectClose(got_var, host.running_var, 1e-4, 1e-6, "running var after 65,536 rows");
}

TEST_F(BatchNormTest, FoldingIntoLinearMatchesLinearThenBatchNorm) {
  auto& ctx = context();
  const uint64_t rows = 40, in = 11, out = 6;
  auto [bn, host] = randomLayer(out, 40);
  const auto hx = test::randomFloats(rows * in, 41), hw = test::randomFloats(out * in, 42);
  const auto hb = test::randomFloats(out, 43);
  for (bool with_bias : {true, false}) {
    SCOPED_TRACE(with_bias ? "bias" : "no bias");
    Tensor x = Tensor::fromHost(ctx, "x", rows, in, hx), w = Tensor::fromHost(ctx, "W", out, in, hw);
    Tensor b = Tensor::fromHost(ctx, "b", 1, out, hb);
    Tensor z(ctx, "z", rows, out), y_bn(ctx, "y_bn", rows, out), y_folded(ctx, "y_folded", rows, out);
    Tensor w_folded(ctx, "W_folded", out, in), b_folded(ctx, "b_folded", 1, out);
    rt::Stream s(ctx);
    linearForward(s, x, w, with_bias ? &b : nullptr, z);
    batchNormInferForward(s, bn, z, y_bn, true);
    foldBatchNorm(s, bn, w, with_bias ? &b : nullptr, w_folded, b_folded);
    linearForward(s, x, w_folded, &b_folded, y_folded, true);
    s.submitAndWait();
    const auto reference = batchNormInferReference(linearReference(hx, hw, with_bias ? &hb : nullptr, rows, in, out),
                                                   rows, out, host, true);
    test::expectClose(y_folded.download(), y_bn.download(), 1e-4, 1e-5, "folded vs BN after Linear");
    test::expectClose(y_folded.download(), reference, 1e-4, 1e-5, "folded vs reference");
  }
}

TEST_F(BatchNormTest, InferenceOverMoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 4, cols = 1;  // one vec4 per row: > 65,535 groups of 64
  BatchNorm1d bn = BatchNorm1d::create(ctx, "bn", cols);
  bn.beta.upload(std::vector<float>{0.5f});
  Tensor x(ctx, "x", rows, cols), y(ctx, "y", rows, cols);
  rt::Stream s(ctx);
  fill(s, x, 2.0f);
  batchNormInferForward(s, bn, x, y);
  s.submitAndWait();
  const auto got = y.download();
  const float want = static_cast<float>(2.0 / std::sqrt(1.0 + 1e-5) + 0.5);
  EXPECT_NEAR(got[65535 * 64 + 1], want, 1e-6);
  EXPECT_NEAR(got.back(), want, 1e-6);
}

TEST_F(BatchNormTest, BadInputsAreErrors) {
  auto& ctx = context();
  BatchNorm1d bn = BatchNorm1d::create(ctx, "norm1_l1", 4);
  BatchNormSaved saved;
  Tensor one_row(ctx, "one_row", 1, 4), y1(ctx, "y1", 1, 4);
  rt::Stream s(ctx);
  EXPECT_THROW(batchNormTrainForward(s, bn, one_row, y1, saved), InputError);
  Tensor x(ctx, "x", 3, 5), y(ctx, "y", 3, 5);
  try {
    batchNormInferForward(s, bn, x, y);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("norm1_l1"), std::string::npos) << e.what();
  }
  Tensor x4(ctx, "x4", 3, 4), dy(ctx, "dy", 3, 4), dx(ctx, "dx", 3, 4);
  EXPECT_THROW(batchNormBackward(s, bn, x4, BatchNormSaved{}, dy, {&dx}), Error);
}

}  // namespace
}  // namespace lightloc::ops
