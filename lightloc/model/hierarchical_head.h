// Part 2 of LightLoc's hierarchical sample classification (paper Sec. 3.2, supplementary): the
// level-1 classifier (ClassifierHead, k1 regions) is followed by a level-2 head that picks one of
// k2 sub-regions inside the level-1 region. Its frame feature is modulated by FiLM (ops/film.h):
// a hyper network maps the level-1 softmax probabilities to per-channel [gamma | beta], so the same
// MLP can tell apart the sub-regions of whichever region the frame is in. Flat fine class
// l1 * k2 + l2 is centre l2 of region l1, as train::kmeansHierarchical numbers them.
#pragma once

#include "ops/nn/layers.h"
#include "ops/nn/module.h"

#include <cstdint>
#include <vector>

namespace lightloc::model {

struct HierarchicalHeadConfig {
  uint64_t in_features = 512;    // C: the pooled encoder feature
  uint64_t level1_classes = 25;  // k1: the conditioning probabilities
  uint64_t classes = 100;        // k2: sub-regions per level-1 region
  uint64_t hyper_hidden = 256;   // hyper network: k1 -> hyper_hidden -> 2C
  uint64_t hidden = 256;         // MLP: C -> hidden (BatchNorm, ReLU) -> k2
  uint64_t seed = 1;             // seeds the PyTorch-style default initialisation
};

// Input rows are [level-1 probabilities (k1) | pooled feature (C)], output rows k2 logits.
// Parameters: hyper1, hyper2 (hyper network), fc1, norm1, fc2 (MLP).
class HierarchicalHead : public ops::Module {
 public:
  // Builds the head with fresh weights; InputError when a width is zero.
  HierarchicalHead(rt::Context& context, const HierarchicalHeadConfig& config);

  const HierarchicalHeadConfig& config() const { return config_; }
  uint64_t inputWidth() const { return config_.level1_classes + config_.in_features; }

  // x: B x (k1 + C) -> B x k2 logits.
  const ops::Tensor& forward(rt::Stream& stream, const ops::Tensor& x, const ops::ForwardContext& context) override;
  // Gradients of every parameter, and of both input parts when need_input_grad.
  const ops::Tensor* backward(rt::Stream& stream, const ops::Tensor& dy, const ops::BackwardOptions& options) override;
  void collectParameters(std::vector<ops::Parameter*>& out) override;
  void collectBuffers(std::vector<ops::ModuleBuffer>& out) override;

 private:
  HierarchicalHeadConfig config_;
  ops::Sequential hyper_;  // k1 -> 2C
  ops::Sequential mlp_;    // C -> k2
  ops::Tensor probabilities_, features_, modulated_, grad_features_, grad_modulation_, grad_probabilities_, input_grad_;
  const ops::Tensor* modulation_ = nullptr;  // hyper_'s output of the last forward
};

// Row-wise softmax of downloaded logits (frames x classes), in double.
std::vector<float> softmaxRows(const std::vector<float>& logits, uint64_t frames, uint64_t classes);

// The hierarchical decision for one frame.
struct HierarchicalClass {
  uint32_t level1 = 0;      // argmax of the level-1 probabilities
  uint32_t level2 = 0;      // argmax of the level-2 probabilities
  uint32_t fine = 0;        // level1 * k2 + level2
  double confidence = 0.0;  // p(level1) * p(level2): the paper's c
};

// Decides every frame from the downloaded level-1 (frames x k1) and level-2 (frames x k2) logits.
std::vector<HierarchicalClass> hierarchicalClasses(const std::vector<float>& level1_logits,
                                                   const std::vector<float>& level2_logits, uint64_t frames,
                                                   uint64_t k1, uint64_t k2);

}  // namespace lightloc::model
