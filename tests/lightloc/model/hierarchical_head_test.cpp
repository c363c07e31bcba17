// The level-2 (hierarchical) classifier: forward against a host reference, backward against
// finite differences at tiny widths, the confidence c = p1 * p2 by hand, and the model file
// round trip with the optional level-2 part.
#include "lightloc/model/hierarchical_head.h"
#include "lightloc/model/lightloc_model.h"

#include "base/error.h"
#include "ops/tensor/tensor_file.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"
#include "tests/support/test_paths.h"

#include <cmath>
#include <string>

namespace lightloc::model {
namespace {

using test::GpuTest;

constexpr uint64_t kRows = 6, kLevel1 = 3, kFeatures = 5, kLevel2 = 4;

HierarchicalHeadConfig tinyHead() {
  HierarchicalHeadConfig c;
  c.in_features = kFeatures;
  c.level1_classes = kLevel1;
  c.classes = kLevel2;
  c.hyper_hidden = 4;
  c.hidden = 6;
  c.seed = 11;
  return c;
}

// Host values of a named parameter.
std::vector<float> parameterValues(ops::Module& m, const std::string& name) {
  for (ops::Parameter* p : ops::parameters(m))
    if (p->name == name) return p->value.download();
  throw Error("no parameter " + name);
}

// y = x W^T + b on the host (W out x in), ReLU when asked.
std::vector<double> linear(const std::vector<double>& x, uint64_t rows, uint64_t in, const std::vector<float>& w,
                           const std::vector<float>& b, uint64_t out, bool relu) {
  std::vector<double> y(rows * out);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t o = 0; o < out; ++o) {
      double s = b[o];
      for (uint64_t i = 0; i < in; ++i) s += x[r * in + i] * w[o * in + i];
      y[r * out + o] = relu ? std::max(s, 0.0) : s;
    }
  }
  return y;
}

// The head's training-mode forward on the host: hyper network, FiLM, Linear, batch-statistics
// BatchNorm (gamma 1, beta 0 as initialised), ReLU, Linear.
std::vector<float> headReference(HierarchicalHead& head, const std::vector<float>& x) {
  const uint64_t width = kLevel1 + kFeatures;
  std::vector<double> p(kRows * kLevel1), f(kRows * kFeatures);
  for (uint64_t r = 0; r < kRows; ++r) {
    for (uint64_t c = 0; c < kLevel1; ++c) p[r * kLevel1 + c] = x[r * width + c];
    for (uint64_t c = 0; c < kFeatures; ++c) f[r * kFeatures + c] = x[r * width + kLevel1 + c];
  }
  const auto h =
      linear(p, kRows, kLevel1, parameterValues(head, "hyper1.weight"), parameterValues(head, "hyper1.bias"), 4, true);
  const auto gb = linear(h, kRows, 4, parameterValues(head, "hyper2.weight"), parameterValues(head, "hyper2.bias"),
                         2 * kFeatures, false);
  std::vector<double> m(kRows * kFeatures);
  for (uint64_t r = 0; r < kRows; ++r)
    for (uint64_t c = 0; c < kFeatures; ++c)
      m[r * kFeatures + c] =
          f[r * kFeatures + c] * (1.0 + gb[r * 2 * kFeatures + c]) + gb[r * 2 * kFeatures + kFeatures + c];
  auto z =
      linear(m, kRows, kFeatures, parameterValues(head, "fc1.weight"), parameterValues(head, "fc1.bias"), 6, false);
  for (uint64_t c = 0; c < 6; ++c) {
    double mean = 0.0, var = 0.0;
    for (uint64_t r = 0; r < kRows; ++r) mean += z[r * 6 + c] / kRows;
    for (uint64_t r = 0; r < kRows; ++r) var += (z[r * 6 + c] - mean) * (z[r * 6 + c] - mean) / kRows;
    for (uint64_t r = 0; r < kRows; ++r) z[r * 6 + c] = std::max((z[r * 6 + c] - mean) / std::sqrt(var + 1e-5), 0.0);
  }
  const auto y =
      linear(z, kRows, 6, parameterValues(head, "fc2.weight"), parameterValues(head, "fc2.bias"), kLevel2, false);
  return std::vector<float>(y.begin(), y.end());
}

class HierarchicalHeadTest : public GpuTest {
 protected:
  // Training-mode logits of `head` on host input x (kRows x (k1 + C)).
  std::vector<float> logits(HierarchicalHead& head, const std::vector<float>& x) {
    ops::Tensor in = ops::Tensor::fromHost(context(), "x", kRows, head.inputWidth(), x);
    rt::Stream s = stream();
    const ops::Tensor& y = head.forward(s, in, {true, nullptr});
    s.submitAndWait();
    return y.download();
  }
};

TEST_F(HierarchicalHeadTest, ForwardMatchesTheHostReference) {
  HierarchicalHead head(context(), tinyHead());
  const auto x = test::randomFloats(kRows * head.inputWidth(), 1);
  test::expectClose(logits(head, x), headReference(head, x), 1e-4, 1e-4, "logits");
}

TEST_F(HierarchicalHeadTest, BackwardMatchesFiniteDifferences) {
  HierarchicalHead head(context(), tinyHead());
  const auto x = test::randomFloats(kRows * head.inputWidth(), 2);
  const auto w = test::randomFloats(kRows * kLevel2, 3);
  ops::Tensor in = ops::Tensor::fromHost(context(), "x", kRows, head.inputWidth(), x);
  ops::Tensor dy = ops::Tensor::fromHost(context(), "dy", kRows, kLevel2, w);
  rt::Stream s = stream();
  head.forward(s, in, {true, nullptr});
  const ops::Tensor* dx = head.backward(s, dy, {true, false});
  s.submitAndWait();
  ASSERT_NE(dx, nullptr);
  size_t worst = 0;
  const auto numeric_x = test::numericGradient(
      [&](const std::vector<float>& v) { return test::weightedSum(logits(head, v), w); }, x, 3e-3);
  EXPECT_TRUE(test::gradientsMatch(dx->download(), numeric_x, 2e-2, 2e-3, &worst)) << "input " << worst;
  // Every parameter group of the hyper network and the MLP.
  for (ops::Parameter* p : ops::parameters(head)) {
    SCOPED_TRACE(p->name);
    const std::vector<float> original = p->value.download();
    const auto numeric = test::numericGradient(
        [&](const std::vector<float>& v) {
          p->value.upload(v);
          return test::weightedSum(logits(head, x), w);
        },
        original, 3e-3);
    p->value.upload(original);
    EXPECT_TRUE(test::gradientsMatch(p->grad.download(), numeric, 2e-2, 2e-3, &worst)) << p->name << " " << worst;
  }
}

TEST_F(HierarchicalHeadTest, ConfidenceIsTheProductOfBothLevels) {
  // Frame 0: level 1 logits (0, ln 3, 0) -> p = (0.2, 0.6, 0.2); level 2 (ln 4, 0) -> (0.8, 0.2).
  // Frame 1: uniform level 1 over 3, level 2 (0, ln 9) -> (0.1, 0.9).
  const std::vector<float> l1 = {0.0f, std::log(3.0f), 0.0f, 1.0f, 1.0f, 1.0f};
  const std::vector<float> l2 = {std::log(4.0f), 0.0f, 0.0f, std::log(9.0f)};
  const auto classes = hierarchicalClasses(l1, l2, 2, 3, 2);
  ASSERT_EQ(classes.size(), 2u);
  EXPECT_EQ(classes[0].level1, 1u);
  EXPECT_EQ(classes[0].level2, 0u);
  EXPECT_EQ(classes[0].fine, 2u);
  EXPECT_NEAR(classes[0].confidence, 0.6 * 0.8, 1e-6);
  EXPECT_EQ(classes[1].level1, 0u);  // ties go to the lowest index
  EXPECT_EQ(classes[1].fine, 1u);
  EXPECT_NEAR(classes[1].confidence, 0.9 / 3.0, 1e-6);
  EXPECT_THROW(softmaxRows(l1, 3, 3), Error);
}

TEST_F(HierarchicalHeadTest, ModelFileKeepsTheLevelTwoPart) {
  EncoderConfig e;
  e.conv_planes = {4, 5, 6, 7, 5, 6, 7, 8, 9};
  ModelConfig config = ModelConfig::released(e, kLevel1);
  config.classifier.hidden1 = 7;
  config.classifier.hidden2 = 6;
  HierarchicalHeadConfig h = tinyHead();
  h.in_features = 9;
  config.hierarchy = h;
  LightLocModel model(context(), config);
  ASSERT_TRUE(model.hierarchical());
  ASSERT_EQ(model.fine_centres.size(), kLevel1 * kLevel2);
  for (size_t i = 0; i < model.fine_centres.size(); ++i) model.fine_centres[i] = Eigen::Vector3d(i, 0.5 * i, -1.0);
  const auto dir = test::makeTempDir();
  model.save(dir / "h.llt");
  const auto loaded = LightLocModel::load(context(), dir / "h.llt");
  ASSERT_TRUE(loaded->hierarchical());
  EXPECT_EQ(loaded->fine_centres, model.fine_centres);
  EXPECT_EQ(loaded->config().toJson(), model.config().toJson());
  const auto pooled_host = test::randomFloats(2 * 9, 4);
  const std::vector<float> probabilities = {0.2f, 0.5f, 0.3f, 0.9f, 0.05f, 0.05f};
  std::vector<float> fine[2];
  LightLocModel* models[2] = {&model, loaded.get()};
  for (int i = 0; i < 2; ++i) {
    ops::Tensor pooled = ops::Tensor::fromHost(context(), "pooled", 2, 9, pooled_host);
    rt::Stream s = stream();
    const ops::Tensor& y = predictFine(s, *models[i], pooled, probabilities);
    s.submitAndWait();
    fine[i] = y.download();
  }
  EXPECT_EQ(fine[0], fine[1]);
  // A model without the level-2 part refuses predictFine; a mismatched hierarchy is refused.
  LightLocModel flat(context(), ModelConfig::released(e, kLevel1));
  EXPECT_FALSE(flat.hierarchical());
  EXPECT_THROW(flat.fineClassifier(), Error);
  config.hierarchy->level1_classes = kLevel1 + 1;
  EXPECT_THROW(LightLocModel(context(), config), InputError);
  // A file whose fine centres do not match k1 * k2 names the field.
  ops::TensorFile file = ops::readTensorFile(dir / "h.llt");
  file.metadata["fine_centres"].erase(0);
  ops::writeTensorFile(dir / "bad.llt", file);
  try {
    LightLocModel::load(context(), dir / "bad.llt");
    FAIL() << "expected an InputError";
  } catch (const InputError& err) {
    EXPECT_NE(std::string(err.what()).find("fine_centres"), std::string::npos) << err.what();
  }
}

}  // namespace
}  // namespace lightloc::model
