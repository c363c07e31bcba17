// Global gradient-norm clipping, torch.nn.utils.clip_grad_norm_ semantics, entirely on the device:
// the norm and the factor min(1, max_norm / (norm + 1e-6)) land in a small device tensor that the
// scale pass or the fused AdamW update (ops/adamw.h) reads, so a step needs no host round trip.
// Deterministic: fixed partial chunks summed in a fixed order.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <cstdint>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops {

// Tensors a multi-tensor shader (AdamW, clipping) takes per dispatch when each needs
// `storage_per_tensor` storage bindings: 8 on GPUs whose per-stage limit allows it, else 1. Always
// 1 on lavapipe: it runs every case of the shaders' slot switch under a lane mask, which measured
// 26x slower for AdamW with 8 slots than with 1, far more than the 32 us a dispatch costs there.
uint32_t tensorsPerDispatch(const rt::Context& context, uint32_t storage_per_tensor);

// `requested` tensors per dispatch (1 or 8; 0 = tensorsPerDispatch), checked against the device.
uint32_t resolveTensorsPerDispatch(const rt::Context& context, uint32_t storage_per_tensor, uint32_t requested);

class GradientClipper {
 public:
  // Clips the gradient tensors `grads` (they share buffers with the caller's tensors) to a global
  // L2 norm of at most `max_norm`. Allocates the state and partial-sum buffers once.
  // `tensors_per_dispatch`: 0 = the device's choice (tensorsPerDispatch), or 1 or 8 (tests).
  GradientClipper(rt::Context& context, std::vector<Tensor> grads, float max_norm = 1.0f,
                  uint32_t tensors_per_dispatch = 0);

  // Records state = [norm, factor] over all gradients: ceil(tensors / slots) + 1 dispatches.
  void recordNorm(rt::Stream& stream) const;
  // Records grads *= factor in place (skip it when AdamW fuses the factor): ceil(tensors / slots).
  void recordScale(rt::Stream& stream) const;

  // F32 1 x 2: [global norm, clip factor], valid after the recorded norm pass has run.
  const Tensor& state() const { return state_; }
  float maxNorm() const { return max_norm_; }

 private:
  rt::Context& context_;
  std::vector<Tensor> grads_;
  float max_norm_;
  Tensor state_;
  Tensor partials_;               // 1 x total partials
  std::vector<uint32_t> chunk4_;  // vec4s per partial, per tensor
  std::vector<uint32_t> first_partial_;
  uint32_t total_partials_ = 0;
  uint32_t norm_slots_ = 1, scale_slots_ = 1;
};

// CPU reference: scales `grads` in place like clip_grad_norm_ and returns {norm, factor} (double).
struct ClipResult {
  double norm = 0.0;
  double factor = 1.0;
};
ClipResult clipGradNormReference(std::vector<std::vector<float>>& grads, double max_norm);

}  // namespace lightloc::ops
