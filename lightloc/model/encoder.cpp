// The encoder as a fixed sequence of sparse convolutions with two feature additions.
#include "lightloc/model/encoder.h"

#include "base/error.h"
#include "ops/activation.h"
#include "ops/elementwise.h"
#include "ops/reduce.h"

#include <cmath>
#include <memory>
#include <random>

namespace lightloc::model {

namespace {

// Layer indices in encoderLayers() order.
enum LayerIndex : size_t {
  kConv1,
  kConv2,
  kConv3,
  kConv4,
  kRes1Conv1,
  kRes1Conv2,
  kRes1Conv3,
  kRes2Conv1,
  kRes2Conv2,
  kRes2Conv3,
  kRes2Skip,
  kLayerCount
};

}  // namespace

std::vector<EncoderLayer> encoderLayers(const EncoderConfig& config) {
  const auto& p = config.conv_planes;
  if (config.in_channels == 0) throw InputError("encoder config: in_channels must be positive");
  for (size_t i = 0; i < p.size(); ++i) {
    if (p[i] == 0) throw InputError("encoder config: conv_planes[" + std::to_string(i) + "] must be positive");
  }
  if (p[6] != p[3]) {
    throw InputError("encoder config: conv_planes[6] (" + std::to_string(p[6]) + ") must equal conv_planes[3] (" +
                     std::to_string(p[3]) + ") for the res1 skip addition");
  }
  // {in, out, kernel size, stride} as in the released layer table.
  return {
      {"conv1", {config.in_channels, p[0], 3, 1}, true},
      {"conv2", {p[0], p[1], 3, 2}, true},
      {"conv3", {p[1], p[2], 3, 2}, true},
      {"conv4", {p[2], p[3], 3, 2}, true},
      {"res1_conv1", {p[3], p[4], 3, 1}, true},
      {"res1_conv2", {p[4], p[5], 1, 1}, true},
      {"res1_conv3", {p[5], p[6], 3, 1}, true},
      {"res2_conv1", {p[6], p[7], 3, 1}, true},
      {"res2_conv2", {p[7], p[8], 1, 1}, true},
      {"res2_conv3", {p[8], p[8], 3, 1}, true},
      {"res2_skip", {p[3], p[8], 1, 1}, false},
  };
}

uint64_t encoderParameterCount(const EncoderConfig& config) {
  uint64_t count = 0;
  for (const EncoderLayer& layer : encoderLayers(config)) {
    count += (uint64_t(layer.conv.volume()) * layer.conv.in_channels + 1) * layer.conv.out_channels;
  }
  return count;
}

Encoder::Encoder(rt::Context& context, const EncoderConfig& config)
    : context_(context), config_(config), layers_(encoderLayers(config)) {
  std::mt19937_64 rng(config.seed);
  weights_.reserve(layers_.size());
  for (const EncoderLayer& layer : layers_) {
    const uint64_t rows = uint64_t(layer.conv.volume()) * layer.conv.in_channels;
    const uint64_t cout = layer.conv.out_channels;
    const std::string prefix = layer.name + ".net.0.";
    // Frozen: no gradient tensors, so the parameters cost only their values in device memory.
    LayerWeights w{ops::Parameter{prefix + "kernel", ops::Tensor(context, prefix + "kernel", rows, cout), {}, false},
                   ops::Parameter{prefix + "bias", ops::Tensor(context, prefix + "bias", 1, cout), {}, false}};
    if (config.trainable) {
      w.kernel.grad = ops::Tensor(context, prefix + "kernel.grad", rows, cout);
      w.bias.grad = ops::Tensor(context, prefix + "bias.grad", 1, cout);
    }
    std::vector<float> kernel(rows * cout), bias(cout, 0.0f);
    if (config.init == EncoderInit::kHeNormal) {
      std::normal_distribution<float> normal(0.0f, std::sqrt(2.0f / static_cast<float>(rows)));
      for (float& v : kernel) v = normal(rng);
    } else {
      const float bound = 1.0f / std::sqrt(static_cast<float>(rows));
      std::uniform_real_distribution<float> uniform(-bound, bound);
      for (float& v : kernel) v = uniform(rng);
      for (float& v : bias) v = uniform(rng);
    }
    w.kernel.value.upload(kernel);
    w.bias.value.upload(bias);
    weights_.push_back(std::move(w));
  }
}

void Encoder::scaleOutput(float factor) {
  if (!(factor > 0.0f) || !std::isfinite(factor)) {
    throw InputError("encoder: output scale must be a positive number, got " + std::to_string(factor));
  }
  for (size_t i = 0; i < layers_.size(); ++i) {
    if (layers_[i].name != "res2_conv3" && layers_[i].name != "res2_skip") continue;
    for (ops::Parameter* p : {&weights_[i].kernel, &weights_[i].bias}) {
      std::vector<float> v = p->value.download();
      for (float& x : v) x *= factor;
      p->value.upload(v);
    }
  }
}

uint64_t Encoder::parameterCount() const {
  uint64_t count = 0;
  for (const LayerWeights& w : weights_) count += w.kernel.value.numel() + w.bias.value.numel();
  return count;
}

ops::sparse::MapPlan Encoder::mapPlan() const {
  ops::sparse::MapPlan plan;
  plan.transposed = config_.trainable;
  // The layers run in this order, each at the tensor stride the strided ones before it reached.
  int32_t tensor_stride = 1;
  for (const EncoderLayer& layer : layers_) {
    const ops::sparse::SparseConvSpec& c = layer.conv;
    if (c.kernel_size > 1 || c.stride > 1) plan.kernel_maps.push_back({tensor_stride, c.kernel_size, c.stride});
    tensor_stride *= c.stride;
  }
  plan.tensor_strides.push_back(tensor_stride);
  return plan;
}

ops::sparse::SparseTensor Encoder::forward(rt::Stream& stream, ops::sparse::CoordinateManager& manager,
                                           const ops::sparse::SparseTensor& in) {
  if (!in.map) throw InputError("encoder input: sparse tensor has no coordinate map");
  if (in.tensorStride() != 1) {
    throw InputError("encoder input: tensor stride is " + std::to_string(in.tensorStride()) + ", expected 1");
  }
  if (!in.features.defined() || in.features.cols() != config_.in_channels || in.features.rows() != in.rows()) {
    throw InputError("encoder input: features are " + std::to_string(in.features.rows()) + " x " +
                     std::to_string(in.features.cols()) + ", expected " + std::to_string(in.rows()) + " x " +
                     std::to_string(config_.in_channels));
  }
  if (config_.trainable) {
    layer_inputs_.assign(kLayerCount, {});
    layer_outputs_.assign(kLayerCount, {});
  }
  ops::sparse::SparseTensor x = runLayer(stream, manager, kConv1, in);
  x = runLayer(stream, manager, kConv2, x);
  x = runLayer(stream, manager, kConv3, x);
  ops::sparse::SparseTensor res = runLayer(stream, manager, kConv4, x);

  x = runLayer(stream, manager, kRes1Conv1, res);
  x = runLayer(stream, manager, kRes1Conv2, x);
  x = runLayer(stream, manager, kRes1Conv3, x);
  // As released: no ReLU after either addition, so the output features can be negative.
  res = addFeatures(stream, res, x, "encoder.res1");

  x = runLayer(stream, manager, kRes2Conv1, res);
  x = runLayer(stream, manager, kRes2Conv2, x);
  x = runLayer(stream, manager, kRes2Conv3, x);
  const ops::sparse::SparseTensor skip = runLayer(stream, manager, kRes2Skip, res);
  return addFeatures(stream, skip, x, "encoder.out");
}

ops::sparse::SparseTensor Encoder::runLayer(rt::Stream& stream, ops::sparse::CoordinateManager& manager, size_t index,
                                            const ops::sparse::SparseTensor& in) {
  static_assert(kLayerCount == 11, "the released encoder has 11 convolutions");
  const EncoderLayer& layer = layers_.at(index);
  const LayerWeights& w = weights_.at(index);
  ops::sparse::SparseTensor out =
      ops::sparse::sparseConvForward(stream, manager, in, layer.conv, w.kernel.value, &w.bias.value, layer.relu);
  if (config_.trainable) {
    layer_inputs_[index] = in;
    layer_outputs_[index] = out;
  }
  return out;
}

ops::sparse::SparseTensor Encoder::addFeatures(rt::Stream& stream, const ops::sparse::SparseTensor& a,
                                               const ops::sparse::SparseTensor& b, const std::string& name) {
  if (a.map != b.map) throw Error(name + ": the summed features live on different coordinate maps");
  ops::sparse::SparseTensor sum{a.map, ops::Tensor(context_, name, a.features.rows(), a.features.cols())};
  ops::add(stream, a.features, b.features, sum.features);
  return sum;
}

ops::Tensor Encoder::backwardSparse(rt::Stream& stream, ops::sparse::CoordinateManager& manager,
                                    const ops::Tensor& d_output, const ops::BackwardOptions& options) {
  if (!config_.trainable) throw Error("encoder: frozen (built without `trainable`), it has no backward");
  if (layer_outputs_.size() != kLayerCount || !layer_outputs_[kRes2Skip].map) {
    throw Error("encoder backward: no forward to differentiate");
  }
  const uint64_t rows = layer_outputs_[kRes2Skip].rows();
  if (!d_output.defined() || d_output.rows() != rows || d_output.cols() != outChannels()) {
    throw Error("encoder backward: output gradient '" + (d_output.defined() ? d_output.name() : std::string("?")) +
                "' must be " + std::to_string(rows) + " x " + std::to_string(outChannels()));
  }
  const bool acc = options.accumulate_params;
  // out = res2_skip(res) + relu-chain(res): the output gradient enters both branches unchanged.
  ops::Tensor g = backwardLayer(stream, manager, kRes2Conv3, reluBackwardOf(stream, kRes2Conv3, d_output), acc);
  g = backwardLayer(stream, manager, kRes2Conv2, reluBackwardOf(stream, kRes2Conv2, g), acc);
  g = backwardLayer(stream, manager, kRes2Conv1, reluBackwardOf(stream, kRes2Conv1, g), acc);
  const ops::Tensor d_skip = backwardLayer(stream, manager, kRes2Skip, d_output, acc);
  const ops::Tensor d_res1 = sumOf(stream, g, d_skip, "encoder.grad.res1");
  // res1 = conv4 output + relu-chain(conv4 output).
  g = backwardLayer(stream, manager, kRes1Conv3, reluBackwardOf(stream, kRes1Conv3, d_res1), acc);
  g = backwardLayer(stream, manager, kRes1Conv2, reluBackwardOf(stream, kRes1Conv2, g), acc);
  g = backwardLayer(stream, manager, kRes1Conv1, reluBackwardOf(stream, kRes1Conv1, g), acc);
  g = sumOf(stream, g, d_res1, "encoder.grad.conv4");
  for (size_t index : {kConv4, kConv3, kConv2, kConv1}) {
    // conv1's input gradient is the scan's: computed only when the caller wants it.
    const bool input_gradient = index != kConv1 || options.need_input_grad;
    g = backwardLayer(stream, manager, index, reluBackwardOf(stream, index, g), acc, input_gradient);
  }
  return g;
}

ops::Tensor Encoder::backwardLayer(rt::Stream& stream, ops::sparse::CoordinateManager& manager, size_t index,
                                   const ops::Tensor& grad_out, bool accumulate, bool input_gradient) {
  LayerWeights& w = weights_.at(index);
  const ops::sparse::SparseTensor& in = layer_inputs_.at(index);
  const ops::sparse::SparseConvSpec& conv = layers_.at(index).conv;
  if (accumulate) {
    const ops::sparse::SparseConvGradients grads =
        ops::sparse::sparseConvBackward(stream, manager, in, conv, w.kernel.value, grad_out, {}, input_gradient);
    ops::accumulateGradient(stream, grads.weights, w.kernel.grad);
    ops::accumulateGradient(stream, grads.bias, w.bias.grad);
    return grads.input;  // undefined without input_gradient
  }
  // Overwriting: the gradients go straight into the parameters' (no copy of the 63 MB of kernels).
  ops::sumColumns(stream, grad_out, w.bias.grad);
  ops::sparse::sparseConvWeightGradient(stream, manager, in, conv, grad_out, w.kernel.grad);
  if (!input_gradient) return {};
  return ops::sparse::sparseConvInputGradient(stream, manager, in, conv, w.kernel.value, grad_out);
}

ops::Tensor Encoder::reluBackwardOf(rt::Stream& stream, size_t index, const ops::Tensor& dy) {
  const ops::Tensor& y = layer_outputs_.at(index).features;
  ops::Tensor dx(context_, layers_.at(index).name + ".grad_pre_relu", y.rows(), y.cols());
  ops::reluBackward(stream, dy, y, dx);
  return dx;
}

ops::Tensor Encoder::sumOf(rt::Stream& stream, const ops::Tensor& a, const ops::Tensor& b, const std::string& name) {
  ops::Tensor sum(context_, name, a.rows(), a.cols());
  ops::add(stream, a, b, sum);
  return sum;
}

const ops::Tensor& Encoder::forward(rt::Stream&, const ops::Tensor&, const ops::ForwardContext&) {
  throw Error("encoder: a sparse network needs coordinates; call forward(stream, manager, sparse tensor)");
}

const ops::Tensor* Encoder::backward(rt::Stream&, const ops::Tensor&, const ops::BackwardOptions&) {
  throw Error("encoder: a sparse network needs coordinates; call backwardSparse(stream, manager, d_output)");
}

void Encoder::collectParameters(std::vector<ops::Parameter*>& out) {
  for (LayerWeights& w : weights_) {
    out.push_back(&w.kernel);
    out.push_back(&w.bias);
  }
}

}  // namespace lightloc::model
