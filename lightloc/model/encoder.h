// LightLoc's scene-agnostic encoder (released `Encoder`, the ACE encoder as 3-D sparse
// convolutions): 11 biased sparse convolutions with ReLU, no normalisation, four of them bringing
// the tensor stride from 1 to 8, then two residual stages. Frozen by default: LightLoc's scene
// heads never update it, so its parameters carry no gradient tensors; backbone pre-training
// (lightloc/train/backbone_trainer.h) builds it with `trainable`, which allocates the gradients and
// makes forward() keep the layer inputs and outputs that backwardSparse() reads. Parameter names and layouts are the
// released state dict's: "<layer>.net.0.kernel" holds [27, Cin, Cout] (or [Cin, Cout] for 1x1 kernels) row-major as a
// (27 Cin) x Cout tensor, "<layer>.net.0.bias" is 1 x Cout.
#pragma once

#include "ops/nn/module.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_tensor.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::model {

// How a fresh encoder's weights are drawn (a file's weights replace them anyway).
enum class EncoderInit {
  kMinkowski,  // MinkowskiConvolution.reset_parameters: kernel and bias uniform in +-1/sqrt(Cin K)
  // Kernel N(0, 2 / (Cin K)), bias 0 (He): an untrained encoder whose features still depend on
  // the input. Under kMinkowski the signal shrinks ~2.4x per ReLU layer while the biases do not,
  // so after 11 layers the features are mostly the propagated biases, nearly the same everywhere.
  kHeNormal,
};

// Widths of the encoder; the defaults are the released ones, tests use small ones.
struct EncoderConfig {
  // conv1..conv4, res1_conv1..3, res2_conv1, res2_conv2 output widths (res2_conv3 and res2_skip
  // produce conv_planes[8]); conv_planes[6] must equal conv_planes[3] for the first residual add.
  std::array<uint32_t, 9> conv_planes = {32, 64, 128, 256, 256, 256, 256, 512, 512};
  uint32_t in_channels = 3;  // the representative point's xyz
  uint64_t seed = 0;         // seeds the initialisation
  EncoderInit init = EncoderInit::kMinkowski;
  // Allocates gradients and keeps the forward's activations for backwardSparse(); off for the
  // frozen encoder of scene training, whose memory then holds only the weights.
  bool trainable = false;
};

// One convolution of the encoder: its state-dict prefix, its shape and whether ReLU follows it.
struct EncoderLayer {
  std::string name;  // e.g. "res1_conv2"
  ops::sparse::SparseConvSpec conv;
  bool relu = true;
};

// The 11 layers in forward order (host only, nothing allocated); InputError for a zero width or
// conv_planes[6] != conv_planes[3].
std::vector<EncoderLayer> encoderLayers(const EncoderConfig& config);
// Trainable scalars of the encoder with `config` (kernels and biases), computed from the shapes.
uint64_t encoderParameterCount(const EncoderConfig& config);

class Encoder : public ops::Module {
 public:
  // Allocates the weights and initialises them as config.init says, drawn layer by layer from a
  // generator seeded with config.seed, so equal configs give bit-identical weights.
  Encoder(rt::Context& context, const EncoderConfig& config);

  const EncoderConfig& config() const { return config_; }
  const std::vector<EncoderLayer>& layers() const { return layers_; }
  // Channels of the output features (conv_planes[8]).
  uint32_t outChannels() const { return config_.conv_planes[8]; }
  // Trainable scalars held by this encoder.
  uint64_t parameterCount() const;
  // The kernel parameter of layer `index` (order of layers()); its bias follows as biasOf().
  ops::Parameter& kernelOf(size_t index) { return weights_.at(index).kernel; }
  ops::Parameter& biasOf(size_t index) { return weights_.at(index).bias; }

  // The coordinate and kernel maps forward() (and, when trainable, backwardSparse()) needs, for
  // CoordinateManager::prepare: built together before the encoder is recorded, they cost two
  // submits instead of two or more per map.
  ops::sparse::MapPlan mapPlan() const;

  // Records the encoder on `in` (tensor stride 1, in_channels features) and returns the output at
  // tensor stride 8 with outChannels() features; the stream keeps the intermediates alive until it
  // is submitted. Builds missing maps through `manager`, which submits the stream when it does.
  // A trainable encoder also keeps every layer's input and output until the next forward.
  ops::sparse::SparseTensor forward(rt::Stream& stream, ops::sparse::CoordinateManager& manager,
                                    const ops::sparse::SparseTensor& in);

  // Records the backward of the last forward (trainable encoders only) for d_output = dL/d(output)
  // (output rows x outChannels()): through the 11 convolutions, the two residual additions and the
  // ReLUs (masked by the stored layer outputs). Writes the parameter gradients, or adds to them when
  // options.accumulate_params (one encoder shared by several heads). Returns dL/d(input features)
  // when options.need_input_grad, else an undefined tensor; the stream keeps every temporary alive.
  // Throws Error for a frozen encoder, a missing forward or a gradient of the wrong shape.
  ops::Tensor backwardSparse(rt::Stream& stream, ops::sparse::CoordinateManager& manager, const ops::Tensor& d_output,
                             const ops::BackwardOptions& options = {});
  bool trainable() const { return config_.trainable; }
  // Multiplies every output feature by `factor` (> 0), exactly: the output is the sum of a ReLU
  // branch and a linear skip, so scaling the kernels and biases of their last layers scales it.
  // InputError for a non-positive or non-finite factor.
  void scaleOutput(float factor);

  // The dense Module forward cannot run a sparse network without coordinates: throws Error
  // pointing to the sparse overload.
  const ops::Tensor& forward(rt::Stream& stream, const ops::Tensor& x, const ops::ForwardContext& context) override;
  // A sparse network needs its coordinate maps: throws Error pointing to backwardSparse().
  const ops::Tensor* backward(rt::Stream& stream, const ops::Tensor& dy, const ops::BackwardOptions& options) override;
  void collectParameters(std::vector<ops::Parameter*>& out) override;

 private:
  struct LayerWeights {
    ops::Parameter kernel;
    ops::Parameter bias;
  };

  // Records layer `index` on `in`.
  ops::sparse::SparseTensor runLayer(rt::Stream& stream, ops::sparse::CoordinateManager& manager, size_t index,
                                     const ops::sparse::SparseTensor& in);
  // Records a + b (same map) into a new tensor called `name`.
  ops::sparse::SparseTensor addFeatures(rt::Stream& stream, const ops::sparse::SparseTensor& a,
                                        const ops::sparse::SparseTensor& b, const std::string& name);

  // Adds layer `index`'s gradients for output gradient `grad_out` (ReLU already applied) to the
  // parameter gradients (or overwrites them) and returns the layer's input gradient (undefined,
  // and not computed, without `input_gradient`).
  ops::Tensor backwardLayer(rt::Stream& stream, ops::sparse::CoordinateManager& manager, size_t index,
                            const ops::Tensor& grad_out, bool accumulate, bool input_gradient = true);
  // Records dy * (layer `index`'s stored output > 0) into a new tensor.
  ops::Tensor reluBackwardOf(rt::Stream& stream, size_t index, const ops::Tensor& dy);
  // Records a + b into a new tensor (gradients meeting at a residual fork).
  ops::Tensor sumOf(rt::Stream& stream, const ops::Tensor& a, const ops::Tensor& b, const std::string& name);

  rt::Context& context_;
  EncoderConfig config_;
  std::vector<EncoderLayer> layers_;
  std::vector<LayerWeights> weights_;
  // Trainable only: each layer's input and output of the last forward (what backward reads).
  std::vector<ops::sparse::SparseTensor> layer_inputs_, layer_outputs_;
};

}  // namespace lightloc::model
