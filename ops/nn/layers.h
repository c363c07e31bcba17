// The layers the LightLoc heads are built from, as Modules (ops/nn/module.h): Linear (optionally with
// a fused ReLU), BatchNorm1d (optionally with a fused ReLU), Dropout and the regressor's residual
// block. Parameter names are PyTorch state-dict keys ("<prefix>.weight", "<prefix>.bias", ...).
//
// Memory: a layer with a fused ReLU masks the incoming gradient into its own forward output during
// backward (the output is dead by then), which saves one activation-sized buffer per layer; the
// output therefore holds the masked gradient after backward() until the next forward().
#pragma once

#include "ops/batchnorm.h"
#include "ops/nn/module.h"

#include <array>
#include <cstdint>
#include <memory>
#include <random>
#include <string>

namespace lightloc::ops {

// y = x W^T + b (W out x in), ReLU after it when `relu`. Parameters "<name>.weight", "<name>.bias".
class LinearLayer : public Module {
 public:
  // PyTorch's default nn.Linear init: W and b uniform in [-1/sqrt(in), 1/sqrt(in)], drawn from `rng`
  // (weights row-major, then the bias), so a seeded generator gives the same layer everywhere.
  LinearLayer(rt::Context& context, const std::string& name, uint64_t in, uint64_t out, bool relu,
              std::mt19937_64& rng);

  uint64_t inFeatures() const { return weight_.value.cols(); }
  uint64_t outFeatures() const { return weight_.value.rows(); }
  bool relu() const { return relu_; }
  // True when the next layer masks this layer's output gradient (see fuseReluBackward).
  bool gradientArrivesMasked() const { return grad_arrives_masked_; }
  Parameter& weight() { return weight_; }
  Parameter& bias() { return bias_; }

  const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) override;
  const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) override;
  void collectParameters(std::vector<Parameter*>& out) override;

 private:
  friend void fuseReluBackward(LinearLayer& relu_layer, LinearLayer& next);
  std::string name_;
  bool relu_;
  bool grad_arrives_masked_ = false;  // the next layer applied this layer's ReLU backward
  bool mask_input_grad_ = false;      // this layer applies the previous layer's ReLU backward
  Parameter weight_, bias_;
  Tensor input_, output_, input_grad_;
};

// Declares that `relu_layer`'s output is `next`'s input, always: `next` then zeroes its input
// gradient where its input is <= 0 inside its dX GEMM, and `relu_layer` skips its own ReLU
// backward (one activation-sized pass and one dispatch fewer). Throws unless `relu_layer` has a
// ReLU and the widths chain.
void fuseReluBackward(LinearLayer& relu_layer, LinearLayer& next);

// torch.nn.BatchNorm1d(features) with ReLU after it when `relu`. Parameters "<name>.weight"
// (gamma), "<name>.bias" (beta); buffers "<name>.running_mean", "<name>.running_var".
class BatchNormLayer : public Module {
 public:
  // PyTorch's initial state: gamma 1, beta 0, running mean 0, running variance 1.
  BatchNormLayer(rt::Context& context, const std::string& name, uint64_t features, bool relu);

  BatchNorm1d& batchNorm() { return bn_; }

  const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) override;
  // Only after a training forward (batch statistics); throws otherwise.
  const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) override;
  void collectParameters(std::vector<Parameter*>& out) override;
  void collectBuffers(std::vector<ModuleBuffer>& out) override;

 private:
  std::string name_;
  bool relu_;
  BatchNorm1d bn_;
  Parameter gamma_, beta_;  // value tensors share bn_'s buffers
  BatchNormSaved saved_;
  bool trained_forward_ = false;
  Tensor input_, output_, input_grad_;
};

// Inverted dropout with probability p in training; the identity at inference (the output is the
// input itself, no copy). `random_stream` distinguishes dropout layers sharing the step's key.
class DropoutLayer : public Module {
 public:
  DropoutLayer(rt::Context& context, std::string name, float p, uint32_t random_stream);

  // Training needs ForwardContext::random_key, which must stay alive until backward().
  const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) override;
  const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) override;
  void collectParameters(std::vector<Parameter*>&) override {}

 private:
  rt::Context& context_;
  std::string name_;
  float p_;
  uint32_t random_stream_;
  const Tensor* key_ = nullptr;  // the training forward's key; null after an inference forward
  Tensor output_, input_grad_;
};

// LightLoc's residual block: out = x + relu(L3(relu(L2(relu(L1(x)))))) with L1: C->C, L2: C->H,
// L3: H->C. `names` are the state-dict prefixes of L1, L2, L3 (e.g. "0c0", "0c1", "0c2").
class ResidualBlock : public Module {
 public:
  ResidualBlock(rt::Context& context, const std::array<std::string, 3>& names, uint64_t channels, uint64_t hidden,
                std::mt19937_64& rng);

  LinearLayer& layer(size_t index) { return *layers_.at(index); }

  const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) override;
  const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) override;
  void collectParameters(std::vector<Parameter*>& out) override;

 private:
  rt::Context& context_;
  std::string name_;
  std::array<std::unique_ptr<LinearLayer>, 3> layers_;
  Tensor output_, input_grad_;
};

}  // namespace lightloc::ops
