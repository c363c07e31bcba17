// LightLoc's scene-agnostic encoder (released `Encoder`, the ACE encoder as 3-D sparse
// convolutions): 11 biased sparse convolutions with ReLU, no normalisation, four of them bringing
// the tensor stride from 1 to 8, then two residual stages. Inference only: LightLoc freezes it, so
// its parameters carry no gradient tensors. Parameter names and layouts are the released state
// dict's: "<layer>.net.0.kernel" holds [27, Cin, Cout] (or [Cin, Cout] for 1x1 kernels) row-major
// as a (27 Cin) x Cout tensor, "<layer>.net.0.bias" is 1 x Cout.
#pragma once

#include "ops/module.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_conv.h"
#include "ops/sparse/sparse_tensor.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::model {

// Widths of the encoder; the defaults are the released ones, tests use small ones.
struct EncoderConfig {
  // conv1..conv4, res1_conv1..3, res2_conv1, res2_conv2 output widths (res2_conv3 and res2_skip
  // produce conv_planes[8]); conv_planes[6] must equal conv_planes[3] for the first residual add.
  std::array<uint32_t, 9> conv_planes = {32, 64, 128, 256, 256, 256, 256, 512, 512};
  uint32_t in_channels = 3;  // the representative point's xyz
  uint64_t seed = 0;         // seeds MinkowskiEngine-style uniform initialisation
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
  // Allocates the weights and initialises them like MinkowskiConvolution.reset_parameters:
  // kernel and bias uniform in +-1/sqrt(Cin * K), drawn layer by layer from a generator seeded
  // with config.seed, so equal configs give bit-identical weights.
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

  // Records the encoder on `in` (tensor stride 1, in_channels features) and returns the output at
  // tensor stride 8 with outChannels() features; the stream keeps the intermediates alive until it
  // is submitted. Builds missing maps through `manager`, which submits the stream when it does.
  ops::sparse::SparseTensor forward(rt::Stream& stream, ops::sparse::CoordinateManager& manager,
                                    const ops::sparse::SparseTensor& in);

  // The dense Module forward cannot run a sparse network without coordinates: throws Error
  // pointing to the sparse overload.
  const ops::Tensor& forward(rt::Stream& stream, const ops::Tensor& x, const ops::ForwardContext& context) override;
  // The encoder is frozen in LightLoc: throws Error.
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

  rt::Context& context_;
  EncoderConfig config_;
  std::vector<EncoderLayer> layers_;
  std::vector<LayerWeights> weights_;
};

}  // namespace lightloc::model
