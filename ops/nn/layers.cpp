// Forward and backward of the head layers on the existing operators (linear, batchnorm, dropout,
// activation, elementwise).
#include "ops/nn/layers.h"

#include "base/error.h"
#include "ops/activation.h"
#include "ops/dropout.h"
#include "ops/elementwise.h"
#include "ops/nn/linear.h"

#include <cmath>
#include <vector>

namespace lightloc::ops {

namespace {

// Throws unless x has `features` columns; names the layer and the tensor.
void requireFeatures(const std::string& layer, const Tensor& x, uint64_t features, const char* what) {
  if (!x.defined() || x.cols() != features) {
    throw Error(layer + ": " + what + " has " + (x.defined() ? std::to_string(x.cols()) : std::string("no")) +
                " columns, expected " + std::to_string(features));
  }
}

// Throws unless a forward ran with `rows` rows before this backward.
void requireForward(const std::string& layer, const Tensor& input, const Tensor& dy) {
  if (!input.defined()) throw Error(layer + ": backward() before forward()");
  if (dy.rows() != input.rows()) {
    throw Error(layer + ": gradient has " + std::to_string(dy.rows()) + " rows, the forward had " +
                std::to_string(input.rows()));
  }
}

}  // namespace

LinearLayer::LinearLayer(rt::Context& context, const std::string& name, uint64_t in, uint64_t out, bool relu,
                         std::mt19937_64& rng)
    : name_(name),
      relu_(relu),
      weight_(makeParameter(context, name + ".weight", out, in)),
      bias_(makeParameter(context, name + ".bias", 1, out, true)) {
  if (in == 0 || out == 0) throw Error("LinearLayer '" + name + "': widths must be positive");
  const float bound = 1.0f / std::sqrt(static_cast<float>(in));
  std::uniform_real_distribution<float> uniform(-bound, bound);
  std::vector<float> w(out * in), b(out);
  for (float& v : w) v = uniform(rng);
  for (float& v : b) v = uniform(rng);
  weight_.value.upload(w);
  bias_.value.upload(b);
}

const Tensor& LinearLayer::forward(rt::Stream& stream, const Tensor& x, const ForwardContext&) {
  requireFeatures(name_, x, inFeatures(), "input");
  input_ = x;
  ensureShape(stream.context(), output_, name_ + ".out", x.rows(), outFeatures());
  linearForward(stream, x, weight_.value, &bias_.value, output_, relu_);
  return output_;
}

const Tensor* LinearLayer::backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) {
  requireForward(name_, input_, dy);
  requireFeatures(name_, dy, outFeatures(), "output gradient");
  const Tensor* masked = &dy;
  if (relu_ && !grad_arrives_masked_) {
    reluBackward(stream, dy, output_, output_);  // the output is dead now: reuse it for the masked gradient
    masked = &output_;
  }
  LinearGradients grads;
  if (options.need_input_grad) {
    ensureShape(stream.context(), input_grad_, name_ + ".input_grad", input_.rows(), inFeatures());
    grads.input = &input_grad_;
    if (mask_input_grad_) grads.input_mask = &input_;  // the input is the previous layer's ReLU output
  }
  grads.weight = &weight_.grad;
  grads.bias = &bias_.grad;
  grads.accumulate_params = options.accumulate_params;
  linearBackward(stream, input_, weight_.value, *masked, grads);
  return options.need_input_grad ? &input_grad_ : nullptr;
}

void LinearLayer::collectParameters(std::vector<Parameter*>& out) {
  out.push_back(&weight_);
  out.push_back(&bias_);
}

BatchNormLayer::BatchNormLayer(rt::Context& context, const std::string& name, uint64_t features, bool relu)
    : name_(name), relu_(relu), bn_(BatchNorm1d::create(context, name, features)) {
  gamma_ = Parameter{name + ".weight", bn_.gamma, Tensor(context, name + ".weight.grad", 1, features), true};
  beta_ = Parameter{name + ".bias", bn_.beta, Tensor(context, name + ".bias.grad", 1, features), true};
}

const Tensor& BatchNormLayer::forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) {
  requireFeatures(name_, x, bn_.features(), "input");
  input_ = x;
  ensureShape(stream.context(), output_, name_ + ".out", x.rows(), bn_.features());
  trained_forward_ = context.training;
  if (context.training) {
    batchNormTrainForward(stream, bn_, x, output_, saved_, relu_);
  } else {
    batchNormInferForward(stream, bn_, x, output_, relu_);
  }
  return output_;
}

const Tensor* BatchNormLayer::backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) {
  requireForward(name_, input_, dy);
  if (!trained_forward_) throw Error(name_ + ": backward() needs a training forward (batch statistics)");
  requireFeatures(name_, dy, bn_.features(), "output gradient");
  const Tensor* masked = &dy;
  if (relu_) {
    reluBackward(stream, dy, output_, output_);  // as LinearLayer: the output is dead now
    masked = &output_;
  }
  BatchNormGradients grads;
  if (options.need_input_grad) {
    ensureShape(stream.context(), input_grad_, name_ + ".input_grad", input_.rows(), bn_.features());
    grads.input = &input_grad_;
  }
  grads.gamma = &gamma_.grad;
  grads.beta = &beta_.grad;
  grads.accumulate_params = options.accumulate_params;
  batchNormBackward(stream, bn_, input_, saved_, *masked, grads);
  return options.need_input_grad ? &input_grad_ : nullptr;
}

void BatchNormLayer::collectParameters(std::vector<Parameter*>& out) {
  out.push_back(&gamma_);
  out.push_back(&beta_);
}

void BatchNormLayer::collectBuffers(std::vector<ModuleBuffer>& out) {
  out.push_back({name_ + ".running_mean", &bn_.running_mean, true});
  out.push_back({name_ + ".running_var", &bn_.running_var, true});
}

DropoutLayer::DropoutLayer(rt::Context& context, std::string name, float p, uint32_t random_stream)
    : context_(context), name_(std::move(name)), p_(p), random_stream_(random_stream) {
  if (!(p >= 0.0f && p < 1.0f))
    throw InputError(name_ + ": dropout probability " + std::to_string(p) + " is outside [0, 1)");
}

const Tensor& DropoutLayer::forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) {
  if (!context.training) {
    key_ = nullptr;
    output_ = x;  // identity at inference: share the input's buffer
    return output_;
  }
  requirePhiloxKey(name_.c_str(), context.random_key);
  key_ = context.random_key;
  ensureShape(context_, output_, name_ + ".out", x.rows(), x.cols());
  dropoutForward(stream, x, output_, {p_, {key_, random_stream_}});
  return output_;
}

const Tensor* DropoutLayer::backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) {
  if (!output_.defined()) throw Error(name_ + ": backward() before forward()");
  if (!options.need_input_grad) return nullptr;
  if (!key_) {
    input_grad_ = dy;  // the inference forward was the identity
    return &input_grad_;
  }
  ensureShape(context_, input_grad_, name_ + ".input_grad", dy.rows(), dy.cols());
  dropoutBackward(stream, dy, input_grad_, {p_, {key_, random_stream_}});
  return &input_grad_;
}

void fuseReluBackward(LinearLayer& relu_layer, LinearLayer& next) {
  if (!relu_layer.relu()) throw Error("fuseReluBackward: '" + relu_layer.name_ + "' has no ReLU");
  if (relu_layer.outFeatures() != next.inFeatures()) {
    throw Error("fuseReluBackward: '" + relu_layer.name_ + "' gives " + std::to_string(relu_layer.outFeatures()) +
                " features, '" + next.name_ + "' takes " + std::to_string(next.inFeatures()));
  }
  relu_layer.grad_arrives_masked_ = true;
  next.mask_input_grad_ = true;
}

ResidualBlock::ResidualBlock(rt::Context& context, const std::array<std::string, 3>& names, uint64_t channels,
                             uint64_t hidden, std::mt19937_64& rng)
    : context_(context), name_(names[0] + "/" + names[2]) {
  layers_[0] = std::make_unique<LinearLayer>(context, names[0], channels, channels, true, rng);
  layers_[1] = std::make_unique<LinearLayer>(context, names[1], channels, hidden, true, rng);
  layers_[2] = std::make_unique<LinearLayer>(context, names[2], hidden, channels, true, rng);
  fuseReluBackward(*layers_[0], *layers_[1]);
  fuseReluBackward(*layers_[1], *layers_[2]);
}

const Tensor& ResidualBlock::forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) {
  const Tensor* y = &x;
  for (auto& layer : layers_) y = &layer->forward(stream, *y, context);
  ensureShape(context_, output_, name_ + ".out", x.rows(), x.cols());
  add(stream, x, *y, output_);
  return output_;
}

const Tensor* ResidualBlock::backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) {
  const Tensor* grad = &dy;
  for (size_t i = layers_.size(); i-- > 0;) {
    BackwardOptions layer_options = options;
    layer_options.need_input_grad = i > 0 || options.need_input_grad;
    grad = layers_[i]->backward(stream, *grad, layer_options);
  }
  if (!options.need_input_grad) return nullptr;
  // The skip connection passes dY through unchanged; the branch adds its input gradient to it.
  ensureShape(context_, input_grad_, name_ + ".input_grad", dy.rows(), dy.cols());
  add(stream, dy, *grad, input_grad_);
  return &input_grad_;
}

void ResidualBlock::collectParameters(std::vector<Parameter*>& out) {
  for (auto& layer : layers_) layer->collectParameters(out);
}

}  // namespace lightloc::ops
