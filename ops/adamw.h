// AdamW with PyTorch's semantics (torch.optim.AdamW: decoupled weight decay, bias corrections),
// one fused shader over a list of parameter tensors: on GPUs each dispatch updates up to 8 tensors;
// on lavapipe, and on devices with fewer than 25 storage bindings per stage, one dispatch per
// tensor (see tensorsPerDispatch). A module packed into an ops::ParameterArena is one tensor, so
// its whole update is one dispatch on every device (the regression head's training step does
// this). m and v are owned here. Learning rate, betas, eps, weight decay and bias corrections live
// in a small device buffer rewritten by setStep(), so a recorded update reads them when it executes.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops {

// PyTorch's AdamW defaults except weight decay, which LightLoc sets to 0.01 (also torch's default).
struct AdamWConfig {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weight_decay = 0.01f;
};

// Throws InputError naming the field when `config` is unusable (PyTorch's checks).
void validateAdamW(const AdamWConfig& config);

class AdamW {
 public:
  // Optimizes params[i] with gradients grads[i] (same shapes, F32; tensors share buffers with the
  // caller's). Allocates zeroed first and second moments and the hyper-parameter buffer.
  // `tensors_per_dispatch`: 0 = the device's choice (tensorsPerDispatch), or 1 or 8 (tests).
  AdamW(rt::Context& context, std::vector<Tensor> params, std::vector<Tensor> grads, const AdamWConfig& config = {},
        uint32_t tensors_per_dispatch = 0);

  // Writes lr and the bias corrections of optimizer step `step` (1-based: PyTorch's state['step']
  // after its increment) to the hyper-parameter buffer. Synchronous; call while no submitted work
  // uses the buffer (between submits). Throws InputError for step 0 or a negative/non-finite lr.
  void setStep(uint64_t step, float lr);

  // Records one update of every parameter with the values of the last setStep() (lr 0 before the
  // first call). `clip_state` is GradientClipper::state(): its factor multiplies every gradient
  // (fused clipping; the gradient tensors stay unscaled). nullptr: factor 1.
  void record(rt::Stream& stream, const Tensor* clip_state = nullptr) const;

  // Dispatches one record() adds.
  uint64_t dispatchesPerStep() const { return (params_.size() + slots_ - 1) / slots_; }
  // F32 1 x 8: lr, beta1, beta2, eps, weight_decay, 1 - beta1^t, sqrt(1 - beta2^t), t.
  const Tensor& hyperParameters() const { return hyper_; }
  const std::vector<Tensor>& firstMoments() const { return m_; }
  const std::vector<Tensor>& secondMoments() const { return v_; }

 private:
  rt::Context& context_;
  AdamWConfig config_;
  std::vector<Tensor> params_, grads_, m_, v_;
  Tensor hyper_;
  Tensor unit_clip_;  // [0, 1]: factor 1 when no clipper is given
  uint32_t slots_ = 1;
};

// CPU reference of one PyTorch AdamW step (double): updates param, m and v in place; `grad_factor`
// multiplies the gradient first (clipping).
void adamwReferenceStep(std::vector<double>& param, const std::vector<float>& grad, std::vector<double>& m,
                        std::vector<double>& v, uint64_t step, double lr, const AdamWConfig& config,
                        double grad_factor = 1.0);

}  // namespace lightloc::ops
