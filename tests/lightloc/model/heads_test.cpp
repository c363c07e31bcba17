// The LightLoc heads: released state-dict names, shapes and parameter counts at full width
// (built, not run), and at small widths output shapes, the regressor forward against a host
// reference, and the classifier in training and inference mode.
#include "lightloc/model/classifier_head.h"
#include "lightloc/model/regressor_head.h"

#include "base/error.h"
#include "ops/batchnorm.h"
#include "ops/nn/linear.h"
#include "ops/philox.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <string>

namespace lightloc::model {
namespace {

using test::GpuTest;

class HeadsTest : public GpuTest {};

// "name[rows, cols]" of every parameter, in order.
std::vector<std::string> describeParameters(ops::Module& m) {
  std::vector<std::string> out;
  for (ops::Parameter* p : ops::parameters(m)) {
    std::string text = p->name;
    text += '[';
    if (!p->vector) text += std::to_string(p->value.rows()) + ",";
    text += std::to_string(p->value.cols());
    text += ']';
    out.push_back(std::move(text));
  }
  return out;
}

TEST_F(HeadsTest, ClassifierFullWidthMatchesReleasedStateDict) {
  ClassifierHeadConfig config;
  config.classes = 25;
  ClassifierHead head(context(), config);
  EXPECT_EQ(ops::parameterCount(head), 401945u);
  EXPECT_EQ(describeParameters(head),
            (std::vector<std::string>{"conv1_l1.weight[512,512]", "conv1_l1.bias[512]", "norm1_l1.weight[512]",
                                      "norm1_l1.bias[512]", "conv2_l1.weight[256,512]", "conv2_l1.bias[256]",
                                      "norm2_l1.weight[256]", "norm2_l1.bias[256]", "conv3_l1.weight[25,256]",
                                      "conv3_l1.bias[25]"}));
  std::vector<ops::ModuleBuffer> buffers;
  head.collectBuffers(buffers);
  ASSERT_EQ(buffers.size(), 4u);
  EXPECT_EQ(buffers[2].name, "norm2_l1.running_mean");
  EXPECT_EQ(buffers[3].value->cols(), 256u);
}

TEST_F(HeadsTest, RegressorFullWidthMatchesReleasedStateDict) {
  const RegressorHeadConfig config = RegressorHeadConfig::fromClasses(25);
  EXPECT_EQ(config.channels, 537u);
  EXPECT_EQ(config.hidden, 1074u);
  RegressorHead head(context(), config);
  EXPECT_EQ(ops::parameterCount(head), 5201922u);
  const std::vector<std::string> got = describeParameters(head);
  ASSERT_EQ(got.size(), 24u);
  const std::vector<std::string> shapes_of_block{"[537,537]", "[537]", "[1074,537]", "[1074]", "[537,1074]", "[537]"};
  const std::vector<std::string> layer_names{"res3_conv1", "res3_conv2", "res3_conv3", "0c0", "0c1",
                                             "0c2",        "1c0",        "1c1",        "1c2"};
  for (size_t l = 0; l < layer_names.size(); ++l) {
    EXPECT_EQ(got[2 * l], layer_names[l] + ".weight" + shapes_of_block[2 * (l % 3)]);
    EXPECT_EQ(got[2 * l + 1], layer_names[l] + ".bias" + shapes_of_block[2 * (l % 3) + 1]);
  }
  EXPECT_EQ(std::vector<std::string>(got.begin() + 18, got.end()),
            (std::vector<std::string>{"fc1.weight[537,537]", "fc1.bias[537]", "fc2.weight[1074,537]", "fc2.bias[1074]",
                                      "fc3.weight[3,1074]", "fc3.bias[3]"}));
  EXPECT_EQ(head.macsPerRow(), 5201922u - (3 * (537 + 1074 + 537) + 537 + 1074 + 3));
}

// Host forward of the regression head from its downloaded parameters.
std::vector<float> regressorReference(RegressorHead& head, const std::vector<float>& x, uint64_t rows) {
  std::vector<std::vector<float>> p;
  for (ops::Parameter* q : ops::parameters(head)) p.push_back(q->value.download());
  size_t next = 0;
  auto layer = [&](const std::vector<float>& in, uint64_t n_in, uint64_t n_out, bool relu) {
    auto out = ops::linearReference(in, p[next], &p[next + 1], rows, n_in, n_out, relu);
    next += 2;
    return out;
  };
  const uint64_t c = head.config().channels, h = head.config().hidden;
  std::vector<float> res = x;
  for (uint64_t b = 0; b < 1 + head.config().head_blocks; ++b) {
    const auto branch = layer(layer(layer(res, c, c, true), c, h, true), h, c, true);
    for (size_t i = 0; i < res.size(); ++i) res[i] += branch[i];
  }
  return layer(layer(layer(res, c, c, true), c, h, true), h, 3, false);
}

TEST_F(HeadsTest, RegressorSmallWidthForwardMatchesReference) {
  auto& ctx = context();
  RegressorHeadConfig config;
  config.channels = 13;
  config.hidden = 26;
  config.seed = 4;
  RegressorHead head(ctx, config);
  EXPECT_EQ(ops::parameterCount(head),
            3 * (13 * 13 + 13 + 13 * 26 + 26 + 26 * 13 + 13) + (13 * 13 + 13) + (13 * 26 + 26) + (26 * 3 + 3));
  for (uint64_t rows : {0, 1, 37}) {
    SCOPED_TRACE(rows);
    const auto hx = test::randomFloats(rows * 13, 9 + rows);
    ops::Tensor x = ops::Tensor::fromHost(ctx, "x", rows, 13, hx);
    rt::Stream s(ctx);
    const ops::Tensor& y = head.forward(s, x, {});
    s.submitAndWait();
    ASSERT_EQ(y.rows(), rows);
    ASSERT_EQ(y.cols(), 3u);
    test::expectClose(y.download(), regressorReference(head, hx, rows), 1e-4, 1e-4, "xyz");
  }
}

TEST_F(HeadsTest, ClassifierSmallWidthTrainAndInference) {
  auto& ctx = context();
  ClassifierHeadConfig config{12, 10, 8, 5, 0.5f, 3};
  ClassifierHead head(ctx, config);
  const uint64_t rows = 16;
  const auto hx = test::randomFloats(rows * 12, 2);
  ops::Tensor x = ops::Tensor::fromHost(ctx, "x", rows, 12, hx);
  ops::Tensor key = ops::makePhiloxKey(ctx, "key", 1, 0);
  rt::Stream s(ctx);
  const ops::Tensor& train_logits = head.forward(s, x, {true, &key});
  ops::Tensor dy = ops::Tensor::fromHost(ctx, "dy", rows, 5, test::randomFloats(rows * 5, 3));
  const ops::Tensor* dx = head.backward(s, dy, {});
  s.submitAndWait();
  ASSERT_EQ(train_logits.rows(), rows);
  ASSERT_EQ(train_logits.cols(), 5u);
  ASSERT_NE(dx, nullptr);
  EXPECT_EQ(dx->cols(), 12u);
  // The training forward moved the running statistics away from PyTorch's initial (0, 1).
  std::vector<ops::ModuleBuffer> buffers;
  head.collectBuffers(buffers);
  const auto mean = buffers[0].value->download();
  double moved = 0.0;
  for (float v : mean) moved += std::abs(v);
  EXPECT_GT(moved, 0.0);

  // Inference: BatchNorm on the running statistics, dropout off (host reference below).
  const ops::Tensor& logits = head.forward(s, x, {});
  s.submitAndWait();
  std::vector<std::vector<float>> p;
  for (ops::Parameter* q : ops::parameters(head)) p.push_back(q->value.download());
  auto bn = [&](size_t param, size_t buffer) {
    ops::BatchNormHost host;
    host.gamma = p[param];
    host.beta = p[param + 1];
    host.running_mean = buffers[buffer].value->download();
    host.running_var = buffers[buffer + 1].value->download();
    return host;
  };
  auto h1 = ops::linearReference(hx, p[0], &p[1], rows, 12, 10);
  h1 = ops::batchNormInferReference(h1, rows, 10, bn(2, 0), true);
  auto h2 = ops::linearReference(h1, p[4], &p[5], rows, 10, 8);
  h2 = ops::batchNormInferReference(h2, rows, 8, bn(6, 2), true);
  test::expectClose(logits.download(), ops::linearReference(h2, p[8], &p[9], rows, 8, 5), 1e-4, 1e-4, "logits");
  // No batch statistics after an inference forward. The layers after the BatchNorm record before
  // it throws: use a stream that ends before the tensors it references.
  rt::Stream refused(ctx);
  EXPECT_THROW(head.backward(refused, dy, {}), Error);
}

TEST_F(HeadsTest, ZeroWidthsAreRefused) {
  RegressorHeadConfig config;
  config.hidden = 0;
  EXPECT_THROW(RegressorHead(context(), config), InputError);
  ClassifierHeadConfig cls;
  cls.classes = 0;
  EXPECT_THROW(ClassifierHead(context(), cls), InputError);
}

}  // namespace
}  // namespace lightloc::model
