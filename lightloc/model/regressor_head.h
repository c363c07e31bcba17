// LightLoc's regression head (released `Reg_Head`), per voxel: C = 512 + k input channels
// ([class feature | encoder feature]), H = 2C; three residual blocks (res3_conv1..3, 0c0..2,
// 1c0..2) of C->C, C->H, H->C with ReLU after each and a skip add, then fc1 C->C, fc2 C->H (ReLU
// after both) and fc3 H->3: the scene coordinate in the mean-centred frame. Parameter names are
// the released state-dict keys.
#pragma once

#include "ops/nn/layers.h"
#include "ops/nn/module.h"

#include <cstdint>

namespace lightloc::model {

// Widths of the regression head. fromClasses() gives the released widths; tests use small ones.
struct RegressorHeadConfig {
  uint64_t channels = 537;   // C = encoder features + classes
  uint64_t hidden = 1074;    // H = int(mlp_ratio * C), mlp_ratio 2
  uint64_t head_blocks = 2;  // residual blocks after res3 ("0c*", "1c*", ...)
  uint64_t seed = 0;         // seeds PyTorch-style default initialisation

  // The released widths for k classes and `encoder_features` (512) encoder channels.
  static RegressorHeadConfig fromClasses(uint64_t classes, uint64_t encoder_features = 512);
};

class RegressorHead : public ops::Module {
 public:
  // Builds the head with freshly initialised weights; InputError when a width is zero.
  RegressorHead(rt::Context& context, const RegressorHeadConfig& config);

  const RegressorHeadConfig& config() const { return config_; }
  // Multiply-adds per row of one forward (sum of in * out over the Linear layers).
  uint64_t macsPerRow() const;
  // FLOPs of one training step (forward, dX for every layer but the first, dW) on `rows` rows.
  double trainingFlops(uint64_t rows) const;

  // x: N x C -> N x 3.
  const ops::Tensor& forward(rt::Stream& stream, const ops::Tensor& x, const ops::ForwardContext& context) override;
  const ops::Tensor* backward(rt::Stream& stream, const ops::Tensor& dy, const ops::BackwardOptions& options) override;
  void collectParameters(std::vector<ops::Parameter*>& out) override { layers_.collectParameters(out); }

 private:
  RegressorHeadConfig config_;
  ops::Sequential layers_;
};

}  // namespace lightloc::model
