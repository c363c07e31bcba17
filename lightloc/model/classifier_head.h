// LightLoc's classification head (released `Cls_Head`): global 512-d frame feature -> k logits,
// Linear -> BatchNorm -> ReLU -> Dropout(0.5) twice, then Linear to k (no softmax). Parameter
// names are the released state-dict keys (conv1_l1, norm1_l1, conv2_l1, norm2_l1, conv3_l1).
#pragma once

#include "ops/nn/layers.h"
#include "ops/nn/module.h"

#include <cstdint>

namespace lightloc::model {

// Widths of the classification head; the defaults are the released ones except `classes`.
struct ClassifierHeadConfig {
  uint64_t in_features = 512;
  uint64_t hidden1 = 512;
  uint64_t hidden2 = 256;
  uint64_t classes = 25;  // k: 25 for (QE)Oxford, 100 for NCLT
  float dropout = 0.5f;
  uint64_t seed = 0;  // seeds PyTorch-style default initialisation
};

class ClassifierHead : public ops::Module {
 public:
  // Builds the head with freshly initialised weights; InputError when a width is zero.
  ClassifierHead(rt::Context& context, const ClassifierHeadConfig& config);

  const ClassifierHeadConfig& config() const { return config_; }

  // x: B x in_features frame features -> B x classes logits (training needs a random key).
  const ops::Tensor& forward(rt::Stream& stream, const ops::Tensor& x, const ops::ForwardContext& context) override;
  const ops::Tensor* backward(rt::Stream& stream, const ops::Tensor& dy, const ops::BackwardOptions& options) override;
  void collectParameters(std::vector<ops::Parameter*>& out) override { layers_.collectParameters(out); }
  void collectBuffers(std::vector<ops::ModuleBuffer>& out) override { layers_.collectBuffers(out); }

 private:
  ClassifierHeadConfig config_;
  ops::Sequential layers_;
};

}  // namespace lightloc::model
