// Launcher for shaders/adamw.comp.
#include "ops/adamw.h"

#include "ops/grad_clip.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace lightloc::ops {

namespace {

constexpr uint32_t kMaxSlots = 8;

// Mirrors `AdamWParams` in shaders/adamw.comp.
struct AdamWParams {
  uint32_t count4[kMaxSlots];
};
static_assert(sizeof(AdamWParams) == 32, "must match shaders/adamw.comp");

// Mirrors the `AdamWHyper` uniform block in shaders/adamw.comp (std140: 8 floats).
struct AdamWHyper {
  float lr, beta1, beta2, eps, weight_decay, bias_correction1, bias_correction2_sqrt, step;
};
static_assert(sizeof(AdamWHyper) == 32, "must match shaders/adamw.comp");

constexpr uint32_t kStoragePerTensor = 3;  // parameter, m, v

}  // namespace

void validateAdamW(const AdamWConfig& c) {
  if (!(c.beta1 >= 0.0f && c.beta1 < 1.0f)) throw InputError("AdamW: 'beta1' must be in [0, 1)");
  if (!(c.beta2 >= 0.0f && c.beta2 < 1.0f)) throw InputError("AdamW: 'beta2' must be in [0, 1)");
  if (!(c.eps >= 0.0f) || !std::isfinite(c.eps)) throw InputError("AdamW: 'eps' must be a non-negative number");
  if (!(c.weight_decay >= 0.0f) || !std::isfinite(c.weight_decay)) {
    throw InputError("AdamW: 'weight_decay' must be a non-negative number");
  }
}

AdamW::AdamW(rt::Context& context, std::vector<Tensor> params, std::vector<Tensor> grads, const AdamWConfig& config,
             uint32_t tensors_per_dispatch)
    : context_(context),
      config_(config),
      params_(std::move(params)),
      grads_(std::move(grads)),
      hyper_(context, "adamw.hyper", 1, 8),
      unit_clip_(context, "adamw.unit_clip", 1, 2),
      slots_(resolveTensorsPerDispatch(context, kStoragePerTensor, tensors_per_dispatch)) {
  validateAdamW(config_);
  if (params_.size() != grads_.size()) {
    throw Error("AdamW: " + std::to_string(params_.size()) + " parameter tensors but " + std::to_string(grads_.size()) +
                " gradient tensors");
  }
  for (size_t i = 0; i < params_.size(); ++i) {
    requireSameShape("AdamW", params_[i], grads_[i]);
    if (params_[i].dtype() != DType::F32 || grads_[i].dtype() != DType::F32) {
      throw Error("AdamW: parameter " + describe(params_[i]) + " and its gradient must be F32");
    }
    if (params_[i].rows() * params_[i].stride() / 4 > UINT32_MAX) {
      throw Error("AdamW: parameter " + describe(params_[i]) + " is too large");
    }
    m_.emplace_back(context, params_[i].name() + ".adam_m", params_[i].rows(), params_[i].cols());
    v_.emplace_back(context, params_[i].name() + ".adam_v", params_[i].rows(), params_[i].cols());
  }
  const float unit[2] = {0.0f, 1.0f};
  unit_clip_.upload(unit);
  setStep(1, 0.0f);
}

void AdamW::setStep(uint64_t step, float lr) {
  if (step == 0) throw InputError("AdamW: 'step' counts from 1 (PyTorch's state['step'] after the increment)");
  if (!(lr >= 0.0f) || !std::isfinite(lr)) throw InputError("AdamW: 'lr' must be a non-negative number");
  // Bias corrections in double on the host, as PyTorch's (non-capturable) implementation does.
  const double t = static_cast<double>(step);
  const AdamWHyper hyper{lr,
                         config_.beta1,
                         config_.beta2,
                         config_.eps,
                         config_.weight_decay,
                         static_cast<float>(1.0 - std::pow(double(config_.beta1), t)),
                         static_cast<float>(std::sqrt(1.0 - std::pow(double(config_.beta2), t))),
                         static_cast<float>(t)};
  float packed[8];
  std::memcpy(packed, &hyper, sizeof(packed));
  hyper_.upload(packed);
}

void AdamW::record(rt::Stream& stream, const Tensor* clip_state) const {
  if (clip_state && (clip_state->rows() != 1 || clip_state->cols() != 2 || clip_state->dtype() != DType::F32)) {
    throw Error("AdamW: clip state " + describe(*clip_state) + " must be GradientClipper::state() (F32 1 x 2)");
  }
  using K = rt::BindingKind;
  std::vector<K> kinds{K::Uniform, K::TexelFloat};
  for (uint32_t s = 0; s < slots_; ++s) kinds.insert(kinds.end(), {K::Storage, K::TexelVec4, K::Storage, K::Storage});
  const rt::Pipeline& p =
      context_.pipelines().get({slots_ == kMaxSlots ? "adamw8" : "adamw1", kinds, sizeof(AdamWParams), {kWorkgroup}});
  const Tensor& clip = clip_state ? *clip_state : unit_clip_;
  for (size_t t0 = 0; t0 < params_.size(); t0 += slots_) {
    AdamWParams params{};
    std::vector<rt::BufferView> views{hyper_.view(), clip.view()};
    uint64_t max_count4 = 0;
    for (uint32_t s = 0; s < slots_; ++s) {
      // Unused slots alias the group's first tensor with a count of 0: bound but never touched.
      const size_t t = t0 + s < params_.size() ? t0 + s : t0;
      views.insert(views.end(), {params_[t].view(), grads_[t].view(), m_[t].view(), v_[t].view()});
      if (t0 + s >= params_.size()) continue;
      params.count4[s] = static_cast<uint32_t>(params_[t].rows() * params_[t].stride() / 4);
      max_count4 = std::max<uint64_t>(max_count4, params.count4[s]);
    }
    stream.dispatch(p, views, &params, slots_, (max_count4 + kWorkgroup - 1) / kWorkgroup, "adamw");
  }
}

void adamwReferenceStep(std::vector<double>& param, const std::vector<float>& grad, std::vector<double>& m,
                        std::vector<double>& v, uint64_t step, double lr, const AdamWConfig& c, double grad_factor) {
  const double b1 = c.beta1, b2 = c.beta2;
  const double bias_correction1 = 1.0 - std::pow(b1, double(step));
  const double bias_correction2_sqrt = std::sqrt(1.0 - std::pow(b2, double(step)));
  for (size_t i = 0; i < param.size(); ++i) {
    const double g = double(grad[i]) * grad_factor;
    param[i] *= 1.0 - lr * double(c.weight_decay);
    m[i] += (1.0 - b1) * (g - m[i]);
    v[i] = b2 * v[i] + (1.0 - b2) * g * g;
    param[i] -= lr / bias_correction1 * m[i] / (std::sqrt(v[i]) / bias_correction2_sqrt + double(c.eps));
  }
}

}  // namespace lightloc::ops
