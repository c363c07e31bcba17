// Launchers for shaders/grad_clip_norm.comp, grad_clip_finish.comp and grad_clip_scale.comp.
#include "ops/grad_clip.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <cmath>

namespace lightloc::ops {

namespace {

constexpr uint32_t kSlots = 8;

// Mirrors `GradClipNormParams` in shaders/grad_clip_norm.comp.
struct GradClipNormParams {
  uint32_t count4[kSlots], chunk4[kSlots], first_partial[kSlots];
};
static_assert(sizeof(GradClipNormParams) == 96, "must match shaders/grad_clip_norm.comp");

// Mirrors `GradClipFinishParams` in shaders/grad_clip_finish.comp.
struct GradClipFinishParams {
  uint32_t partials;
  float max_norm;
};
static_assert(sizeof(GradClipFinishParams) == 8, "must match shaders/grad_clip_finish.comp");

// Mirrors `GradClipScaleParams` in shaders/grad_clip_scale.comp.
struct GradClipScaleParams {
  uint32_t count4[kSlots];
};
static_assert(sizeof(GradClipScaleParams) == 32, "must match shaders/grad_clip_scale.comp");

// Partials per tensor stay at most this many (the finish pass sums them all); a partial covers at
// least kMinChunk4 vec4s and never so many that a lane passes lavapipe's 65,535 loop iterations.
constexpr uint64_t kMaxPartialsPerTensor = 4096;  // spreads one flat arena (ops/nn/parameter_arena.h) over many lanes
constexpr uint64_t kMinChunk4 = 64;
constexpr uint64_t kLoopBudget = 50000;

}  // namespace

namespace {

bool deviceAllowsEightSlots(const rt::Context& context, uint32_t storage_per_tensor) {
  VkPhysicalDeviceProperties props{};
  vkGetPhysicalDeviceProperties(context.physicalDevice(), &props);
  return props.limits.maxPerStageDescriptorStorageBuffers >= kSlots * storage_per_tensor + 1;
}

}  // namespace

uint32_t tensorsPerDispatch(const rt::Context& context, uint32_t storage_per_tensor) {
  if (context.isLavapipe()) return 1;
  return deviceAllowsEightSlots(context, storage_per_tensor) ? kSlots : 1;
}

uint32_t resolveTensorsPerDispatch(const rt::Context& context, uint32_t storage_per_tensor, uint32_t requested) {
  if (requested == 0) return tensorsPerDispatch(context, storage_per_tensor);
  if (requested == 1) return 1;
  if (requested == kSlots && deviceAllowsEightSlots(context, storage_per_tensor)) return kSlots;
  throw Error("tensors per dispatch must be 0 (device choice), 1 or 8 within the device's binding limits, got " +
              std::to_string(requested));
}

GradientClipper::GradientClipper(rt::Context& context, std::vector<Tensor> grads, float max_norm,
                                 uint32_t tensors_per_dispatch)
    : context_(context),
      grads_(std::move(grads)),
      max_norm_(max_norm),
      state_(context, "grad_clip.state", 1, 2),
      norm_slots_(resolveTensorsPerDispatch(context, 0, tensors_per_dispatch)),
      scale_slots_(resolveTensorsPerDispatch(context, 1, tensors_per_dispatch)) {
  if (!(max_norm > 0.0f) || !std::isfinite(max_norm)) {
    throw InputError("gradient clipping: 'max_norm' must be a positive number, got " + std::to_string(max_norm));
  }
  uint64_t total = 0;
  for (const Tensor& g : grads_) {
    requireDefined("GradientClipper", g, "gradient");
    if (g.dtype() != DType::F32) throw Error("GradientClipper: gradient " + describe(g) + " must be F32");
    const uint64_t count4 = g.rows() * g.stride() / 4;
    if (count4 > UINT32_MAX) throw Error("GradientClipper: gradient " + describe(g) + " is too large");
    const uint64_t chunk4 = std::max(kMinChunk4, (count4 + kMaxPartialsPerTensor - 1) / kMaxPartialsPerTensor);
    if (chunk4 > kLoopBudget) throw Error("GradientClipper: gradient " + describe(g) + " is too large");
    chunk4_.push_back(static_cast<uint32_t>(chunk4));
    first_partial_.push_back(static_cast<uint32_t>(total));
    total += (count4 + chunk4 - 1) / chunk4;
  }
  const uint32_t sg = context.limits().subgroup_size;
  if ((total + sg - 1) / sg > kLoopBudget) throw Error("GradientClipper: too many gradient tensors");
  total_partials_ = static_cast<uint32_t>(total);
  partials_ = Tensor(context, "grad_clip.partials", 1, std::max<uint64_t>(total, 1));
}

void GradientClipper::recordNorm(rt::Stream& stream) const {
  using K = rt::BindingKind;
  const uint32_t slots = norm_slots_;
  std::vector<K> kinds{K::Storage};
  kinds.insert(kinds.end(), slots, K::TexelVec4);
  const rt::Pipeline& norm = context_.pipelines().get(
      {slots == kSlots ? "grad_clip_norm8" : "grad_clip_norm1", kinds, sizeof(GradClipNormParams), {kWorkgroup}});
  const uint32_t sg = context_.limits().subgroup_size;
  const rt::Pipeline& finish =
      context_.pipelines().get({"grad_clip_finish", {K::Storage, K::Storage}, sizeof(GradClipFinishParams), {sg}});
  for (size_t t0 = 0; t0 < grads_.size(); t0 += slots) {
    GradClipNormParams params{};
    std::vector<rt::BufferView> views{partials_.view()};
    uint64_t max_partials = 0;
    for (uint32_t s = 0; s < slots; ++s) {
      const size_t t = t0 + s;
      // Unused slots alias the first tensor with a count of 0: they are bound but never read.
      views.push_back(grads_[t < grads_.size() ? t : t0].view());
      if (t >= grads_.size()) continue;
      const uint64_t count4 = grads_[t].rows() * grads_[t].stride() / 4;
      params.count4[s] = static_cast<uint32_t>(count4);
      params.chunk4[s] = chunk4_[t];
      params.first_partial[s] = first_partial_[t];
      max_partials = std::max(max_partials, (count4 + chunk4_[t] - 1) / chunk4_[t]);
    }
    stream.dispatch(norm, views, &params, slots, (max_partials + kWorkgroup - 1) / kWorkgroup, "grad_clip_norm");
  }
  GradClipFinishParams fp{total_partials_, max_norm_};
  stream.dispatch(finish, {partials_.view(), state_.view()}, &fp, 1, 1, "grad_clip_finish");
}

void GradientClipper::recordScale(rt::Stream& stream) const {
  const uint32_t slots = scale_slots_;
  using K = rt::BindingKind;
  std::vector<K> kinds{K::TexelFloat};
  kinds.insert(kinds.end(), slots, K::Storage);
  const rt::Pipeline& scale = context_.pipelines().get(
      {slots == kSlots ? "grad_clip_scale8" : "grad_clip_scale1", kinds, sizeof(GradClipScaleParams), {kWorkgroup}});
  for (size_t t0 = 0; t0 < grads_.size(); t0 += slots) {
    GradClipScaleParams params{};
    std::vector<rt::BufferView> views{state_.view()};
    uint64_t max_count4 = 0;
    for (uint32_t s = 0; s < slots; ++s) {
      const size_t t = t0 + s;
      views.push_back(grads_[t < grads_.size() ? t : t0].view());
      if (t >= grads_.size()) continue;
      params.count4[s] = static_cast<uint32_t>(grads_[t].rows() * grads_[t].stride() / 4);
      max_count4 = std::max<uint64_t>(max_count4, params.count4[s]);
    }
    stream.dispatch(scale, views, &params, slots, (max_count4 + kWorkgroup - 1) / kWorkgroup, "grad_clip_scale");
  }
}

ClipResult clipGradNormReference(std::vector<std::vector<float>>& grads, double max_norm) {
  double sum = 0.0;
  for (const auto& g : grads)
    for (float x : g) sum += double(x) * double(x);
  ClipResult r;
  r.norm = std::sqrt(sum);
  r.factor = std::min(1.0, max_norm / (r.norm + 1e-6));
  for (auto& g : grads)
    for (float& x : g) x = static_cast<float>(double(x) * r.factor);
  return r;
}

}  // namespace lightloc::ops
