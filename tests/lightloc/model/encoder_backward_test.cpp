// Backward of the trainable encoder: parameter and input gradients against central finite
// differences of the GPU forward (loss = weighted sum of the outputs), accumulation, determinism,
// and the frozen encoder's refusal.
#include "lightloc/model/encoder.h"

#include "base/error.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <optional>
#include <random>
#include <string>

namespace lightloc::model {
namespace {

using ops::sparse::CoordinateManager;
using ops::sparse::SparseTensor;

class EncoderBackwardTest : public test::GpuTest {
 protected:
  // Tiny distinct widths: a swapped layer in the backward changes a shape.
  static EncoderConfig tinyConfig(bool trainable) {
    EncoderConfig config;
    config.conv_planes = {2, 3, 3, 4, 3, 3, 4, 4, 5};
    config.seed = 1;
    config.trainable = trainable;
    return config;
  }

  // A handful of voxels of two frames spread over a few stride-8 cells, so that every stride-2
  // layer merges some voxels and the stride-8 3x3x3 convolutions see neighbours.
  void SetUp() override {
    GpuTest::SetUp();
    std::mt19937_64 rng(3);
    std::uniform_int_distribution<int32_t> coord(-12, 11);
    for (int32_t b = 0; b < 2; ++b) {
      for (int i = 0; i < 14; ++i) {
        const std::array<int32_t, 4> c{b, coord(rng), coord(rng), coord(rng) / 3};
        bool seen = false;
        for (size_t r = 0; r < coords_.size(); r += 4) {
          seen = seen || std::equal(c.begin(), c.end(), coords_.begin() + long(r));
        }
        if (!seen) coords_.insert(coords_.end(), c.begin(), c.end());
      }
    }
    features_ = test::randomFloats(coords_.size() / 4 * 3, 5, -2.0f, 2.0f);
    rt::Stream s(context());
    input_.map = manager_.fromCoordinates(s, coords_, 1);
    input_.features = ops::Tensor::fromHost(context(), "points", input_.rows(), 3, features_);
  }

  // Runs the forward on the fixed input and returns the output features.
  std::vector<float> forward(Encoder& encoder) {
    rt::Stream s(context());
    const SparseTensor out = encoder.forward(s, manager_, input_);
    s.submitAndWait();
    out_rows_ = out.rows();
    return out.features.download();
  }

  // Forward, then backward of sum(w * out): returns dL/d(input features).
  std::vector<float> backward(Encoder& encoder, const std::vector<float>& w, bool accumulate) {
    forward(encoder);
    const ops::Tensor d_out = ops::Tensor::fromHost(context(), "d_out", out_rows_, encoder.outChannels(), w);
    rt::Stream s(context());
    const ops::Tensor d_in = encoder.backwardSparse(s, manager_, d_out, {true, accumulate});
    s.submitAndWait();
    return d_in.download();
  }

  // Central difference of the loss along one scalar, or nullopt at a ReLU kink: the loss is
  // piecewise linear in any single scalar, so the forward and backward differences agree exactly
  // (up to rounding) unless a pre-activation crosses zero within the step; then it is skipped.
  std::optional<double> centralDifference(const std::function<double(float)>& loss_at, float x0) {
    constexpr float kStep = 1e-3f;
    const double here = loss_at(x0), up = loss_at(x0 + kStep), down = loss_at(x0 - kStep);
    const double forward = (up - here) / kStep, backward = (here - down) / kStep;
    if (std::abs(forward - backward) > 4e-3 + 1e-2 * std::abs(forward)) return std::nullopt;
    return (up - down) / (2.0 * kStep);
  }

  CoordinateManager manager_{context()};
  std::vector<int32_t> coords_;
  std::vector<float> features_;
  SparseTensor input_;
  uint64_t out_rows_ = 0;
};

TEST_F(EncoderBackwardTest, ParameterGradientsMatchFiniteDifferences) {
  Encoder encoder(context(), tinyConfig(true));
  const std::vector<float> out0 = forward(encoder);
  ASSERT_GE(out_rows_, 4u);
  const std::vector<float> w = test::randomFloats(out0.size(), 9);
  backward(encoder, w, false);

  std::mt19937_64 rng(11);
  size_t checked = 0, skipped = 0;
  for (size_t layer = 0; layer < encoder.layers().size(); ++layer) {
    for (ops::Parameter* p : {&encoder.kernelOf(layer), &encoder.biasOf(layer)}) {
      const std::vector<float> analytic = p->grad.download();
      std::vector<float> values = p->value.download();
      // Up to 6 random entries of each kernel and bias (all of a tiny bias).
      std::vector<size_t> picks;
      for (size_t i = 0; i < values.size(); ++i) picks.push_back(i);
      std::shuffle(picks.begin(), picks.end(), rng);
      picks.resize(std::min<size_t>(picks.size(), 6));
      for (size_t i : picks) {
        const float x0 = values[i];
        auto loss_at = [&](float x) {
          values[i] = x;
          p->value.upload(values);
          return test::weightedSum(forward(encoder), w);
        };
        const std::optional<double> numeric = centralDifference(loss_at, x0);
        values[i] = x0;
        p->value.upload(values);
        if (!numeric) {
          ++skipped;
          continue;
        }
        ++checked;
        EXPECT_NEAR(analytic[i], *numeric, 4e-3 + 1e-2 * std::abs(*numeric)) << p->name << "[" << i << "]";
      }
    }
  }
  // The kink filter must leave almost every scalar checked, or the test would prove nothing.
  EXPECT_GE(checked, 9 * (checked + skipped) / 10) << skipped << " skipped at ReLU kinks";
  EXPECT_GE(checked, 80u);
}

TEST_F(EncoderBackwardTest, InputGradientMatchesFiniteDifferences) {
  Encoder encoder(context(), tinyConfig(true));
  const std::vector<float> w = test::randomFloats(forward(encoder).size(), 13);
  const std::vector<float> analytic = backward(encoder, w, false);
  ASSERT_EQ(analytic.size(), features_.size());
  size_t checked = 0;
  for (size_t i = 0; i < features_.size(); i += 3) {
    const float x0 = features_[i];
    std::vector<float> moved = features_;
    auto loss_at = [&](float x) {
      moved[i] = x;
      input_.features.upload(moved);
      return test::weightedSum(forward(encoder), w);
    };
    const std::optional<double> numeric = centralDifference(loss_at, x0);
    input_.features.upload(features_);
    if (!numeric) continue;
    ++checked;
    EXPECT_NEAR(analytic[i], *numeric, 4e-3 + 1e-2 * std::abs(*numeric)) << "input feature " << i;
  }
  EXPECT_GE(checked, features_.size() / 3 * 9 / 10);
}

TEST_F(EncoderBackwardTest, AccumulatesAndIsDeterministic) {
  Encoder encoder(context(), tinyConfig(true));
  const std::vector<float> w = test::randomFloats(forward(encoder).size(), 17);
  const std::vector<float> d_in1 = backward(encoder, w, false);
  std::vector<std::vector<float>> once;
  for (ops::Parameter* p : ops::parameters(encoder)) once.push_back(p->grad.download());
  // A second overwrite run is bit-identical; an accumulating one doubles every gradient exactly.
  EXPECT_EQ(backward(encoder, w, false), d_in1);
  size_t index = 0;
  for (ops::Parameter* p : ops::parameters(encoder)) EXPECT_EQ(p->grad.download(), once[index++]) << p->name;
  backward(encoder, w, true);
  index = 0;
  for (ops::Parameter* p : ops::parameters(encoder)) {
    std::vector<float> twice = once[index++];
    for (float& v : twice) v *= 2.0f;
    EXPECT_EQ(p->grad.download(), twice) << p->name;
  }
  // Gradient reaches every layer's bias (a dead network would pass the comparisons above).
  for (size_t layer = 0; layer < encoder.layers().size(); ++layer) {
    const std::vector<float> g = encoder.biasOf(layer).grad.download();
    EXPECT_TRUE(std::any_of(g.begin(), g.end(), [](float v) { return v != 0.0f; })) << encoder.layers()[layer].name;
  }
}

TEST_F(EncoderBackwardTest, FrozenEncoderHasNoGradientsAndRefusesBackward) {
  Encoder frozen(context(), tinyConfig(false));
  for (ops::Parameter* p : ops::parameters(frozen)) EXPECT_FALSE(p->grad.defined()) << p->name;
  const std::vector<float> out = forward(frozen);
  const ops::Tensor d_out = ops::Tensor::fromHost(context(), "d_out", out_rows_, frozen.outChannels(), out);
  rt::Stream s(context());
  EXPECT_THROW(frozen.backwardSparse(s, manager_, d_out), Error);

  Encoder trainable(context(), tinyConfig(true));
  EXPECT_THROW(trainable.backwardSparse(s, manager_, d_out), Error);  // no forward yet
  forward(trainable);
  const ops::Tensor wrong(context(), "wrong", out_rows_, 4);
  EXPECT_THROW(trainable.backwardSparse(s, manager_, wrong), Error);
}

}  // namespace
}  // namespace lightloc::model
