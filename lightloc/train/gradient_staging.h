// Host staging of a model's gradients for the exchange between ranks: the gradient tensors laid
// end to end in one flat float vector (each tensor's rows x cols values, no padding), downloaded
// before the allreduce and uploaded after it. Owns nothing but the layout; the tensors are views.
#pragma once

#include "lightloc/parallel/communicator.h"
#include "ops/nn/module.h"
#include "ops/tensor/tensor.h"

#include <span>
#include <vector>

namespace lightloc::train {

class GradientStaging {
 public:
  // The layout of `grads` (tensor i at offset(i), rows x cols floats).
  explicit GradientStaging(std::vector<ops::Tensor> grads);

  // Floats of the flat vector.
  size_t elements() const { return elements_; }
  size_t offset(size_t tensor) const { return offsets_.at(tensor); }
  size_t tensors() const { return grads_.size(); }

  // Copies every gradient into flat[0, elements()); tensors with `keep[i]` false (when given) are
  // written as zeros: a rank that did not touch a head must not send that head's stale gradient.
  void download(std::span<float> flat, const std::vector<bool>* keep = nullptr) const;
  // Copies flat[0, elements()) back into the gradient tensors.
  void upload(std::span<const float> flat) const;

 private:
  std::vector<ops::Tensor> grads_;
  std::vector<size_t> offsets_;
  size_t elements_ = 0;
};

// Makes every rank's values of `parameters` rank `root`'s (ranks on different devices may differ in
// the last bits after the phases every rank runs alike).
void broadcastParameters(parallel::Communicator& comm, const std::vector<ops::Parameter*>& parameters, int root = 0);

}  // namespace lightloc::train
