// The classification head as a Sequential of ops/ layers.
#include "lightloc/model/classifier_head.h"

#include "base/error.h"

#include <random>

namespace lightloc::model {

ClassifierHead::ClassifierHead(rt::Context& context, const ClassifierHeadConfig& config) : config_(config) {
  if (!config.in_features || !config.hidden1 || !config.hidden2 || !config.classes) {
    throw InputError("classifier head: in_features, hidden1, hidden2 and classes must be positive");
  }
  std::mt19937_64 rng(config.seed);
  using namespace ops;
  // ReLU is fused into the BatchNorm pass; dropout streams 1 and 2 keep the two masks independent.
  layers_.add(std::make_unique<LinearLayer>(context, "conv1_l1", config.in_features, config.hidden1, false, rng));
  layers_.add(std::make_unique<BatchNormLayer>(context, "norm1_l1", config.hidden1, true));
  layers_.add(std::make_unique<DropoutLayer>(context, "dp1_l1", config.dropout, 1));
  layers_.add(std::make_unique<LinearLayer>(context, "conv2_l1", config.hidden1, config.hidden2, false, rng));
  layers_.add(std::make_unique<BatchNormLayer>(context, "norm2_l1", config.hidden2, true));
  layers_.add(std::make_unique<DropoutLayer>(context, "dp2_l1", config.dropout, 2));
  layers_.add(std::make_unique<LinearLayer>(context, "conv3_l1", config.hidden2, config.classes, false, rng));
}

const ops::Tensor& ClassifierHead::forward(rt::Stream& stream, const ops::Tensor& x,
                                           const ops::ForwardContext& context) {
  return layers_.forward(stream, x, context);
}

const ops::Tensor* ClassifierHead::backward(rt::Stream& stream, const ops::Tensor& dy,
                                            const ops::BackwardOptions& options) {
  return layers_.backward(stream, dy, options);
}

}  // namespace lightloc::model
