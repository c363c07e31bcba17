// Launchers for shaders/activation.comp (row-chunked to respect binding limits) and references.
#include "ops/activation.h"
#include "ops/launch_limits.h"

#include "ops/elementwise.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>

namespace lightloc::ops {

namespace {

// Mirrors `ActivationParams` in shaders/activation.comp.
struct ActivationParams {
  uint32_t count4, stride4, cols, op;
};
static_assert(sizeof(ActivationParams) == 16, "must match shaders/activation.comp");

enum Op : uint32_t { kReluForward = 0, kReluBackward = 1 };

void run(rt::Stream& stream, Op op, const Tensor& x, const Tensor& y, Tensor& out, const char* label) {
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe = ctx.pipelines().get(
      {"activation", {K::TexelVec4, K::TexelVec4, K::Storage}, sizeof(ActivationParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    ActivationParams params{static_cast<uint32_t>(n * out.stride() / 4), static_cast<uint32_t>(out.stride() / 4),
                            static_cast<uint32_t>(out.cols()), op};
    stream.dispatchLinear(pipe, {x.rowView(r0, n), y.rowView(r0, n), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, label);
  }
}

}  // namespace

void reluForward(rt::Stream& stream, const Tensor& x, Tensor& y) {
  requireSameShape("reluForward", x, y);
  run(stream, kReluForward, x, x, y, "relu");
}

void reluBackward(rt::Stream& stream, const Tensor& dy, const Tensor& y, Tensor& dx) {
  requireSameShape("reluBackward", dy, y);
  requireSameShape("reluBackward", dy, dx);
  run(stream, kReluBackward, dy, y, dx, "relu_backward");
}

void accumulateGradient(rt::Stream& stream, const Tensor& grad, Tensor& into) {
  requireSameShape("accumulateGradient", grad, into);
  axpy(stream, 1.0f, grad, into);
}

std::vector<float> reluReference(const std::vector<float>& x) {
  std::vector<float> y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = x[i] > 0.0f ? x[i] : 0.0f;
  return y;
}

std::vector<float> reluBackwardReference(const std::vector<float>& dy, const std::vector<float>& y) {
  std::vector<float> dx(dy.size());
  for (size_t i = 0; i < dy.size(); ++i) dx[i] = y[i] > 0.0f ? dy[i] : 0.0f;
  return dx;
}

}  // namespace lightloc::ops
