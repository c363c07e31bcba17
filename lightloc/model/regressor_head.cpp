// The regression head as a Sequential of residual blocks and Linear layers.
#include "lightloc/model/regressor_head.h"

#include "base/error.h"

#include <random>
#include <string>

namespace lightloc::model {

RegressorHeadConfig RegressorHeadConfig::fromClasses(uint64_t classes, uint64_t encoder_features) {
  RegressorHeadConfig config;
  config.channels = encoder_features + classes;
  config.hidden = 2 * config.channels;
  return config;
}

RegressorHead::RegressorHead(rt::Context& context, const RegressorHeadConfig& config) : config_(config) {
  if (!config.channels || !config.hidden) throw InputError("regressor head: channels and hidden must be positive");
  const uint64_t c = config.channels, h = config.hidden;
  std::mt19937_64 rng(config.seed);
  using namespace ops;
  layers_.add(std::make_unique<ResidualBlock>(
      context, std::array<std::string, 3>{"res3_conv1", "res3_conv2", "res3_conv3"}, c, h, rng));
  for (uint64_t b = 0; b < config.head_blocks; ++b) {
    const std::string p = std::to_string(b);
    layers_.add(
        std::make_unique<ResidualBlock>(context, std::array<std::string, 3>{p + "c0", p + "c1", p + "c2"}, c, h, rng));
  }
  LinearLayer& fc1 = layers_.add(std::make_unique<LinearLayer>(context, "fc1", c, c, true, rng));
  LinearLayer& fc2 = layers_.add(std::make_unique<LinearLayer>(context, "fc2", c, h, true, rng));
  LinearLayer& fc3 = layers_.add(std::make_unique<LinearLayer>(context, "fc3", h, 3, false, rng));
  fuseReluBackward(fc1, fc2);
  fuseReluBackward(fc2, fc3);
}

uint64_t RegressorHead::macsPerRow() const {
  const uint64_t c = config_.channels, h = config_.hidden;
  const uint64_t block = c * c + c * h + h * c;
  return (1 + config_.head_blocks) * block + c * c + c * h + h * 3;
}

double RegressorHead::trainingFlops(uint64_t rows) const {
  // Forward, dW and dX each cost 2 * rows * in * out; the first layer needs no dX.
  const double c = double(config_.channels);
  return 2.0 * double(rows) * (3.0 * double(macsPerRow()) - c * c);
}

const ops::Tensor& RegressorHead::forward(rt::Stream& stream, const ops::Tensor& x,
                                          const ops::ForwardContext& context) {
  return layers_.forward(stream, x, context);
}

const ops::Tensor* RegressorHead::backward(rt::Stream& stream, const ops::Tensor& dy,
                                           const ops::BackwardOptions& options) {
  return layers_.backward(stream, dy, options);
}

}  // namespace lightloc::model
