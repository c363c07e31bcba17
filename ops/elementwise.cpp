// Launchers for shaders/elementwise.comp; large tensors are processed in row chunks that respect
// the device's binding limits.
#include "ops/elementwise.h"
#include "ops/launch_limits.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>

namespace lightloc::ops {

namespace {

// Mirrors `ElementwiseParams` in shaders/elementwise.comp.
struct ElementwiseParams {
  uint32_t count4, stride4, cols, op;
  float s;
};
static_assert(sizeof(ElementwiseParams) == 20, "must match shaders/elementwise.comp");

enum ElementwiseOp : uint32_t { kFill = 0, kAdd = 1, kScale = 2, kAxpy = 3 };

const rt::Pipeline& pipeline(rt::Context& ctx) {
  using K = rt::BindingKind;
  return ctx.pipelines().get(
      {"elementwise", {K::TexelVec4, K::TexelVec4, K::Storage}, sizeof(ElementwiseParams), {kWorkgroup}});
}

void run(rt::Stream& stream, ElementwiseOp op, const Tensor* a, const Tensor* b, Tensor& out, float s,
         const char* label) {
  rt::Context& ctx = out.context();
  const rt::Pipeline& p = pipeline(ctx);
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    ElementwiseParams params{static_cast<uint32_t>(n * out.stride() / 4), static_cast<uint32_t>(out.stride() / 4),
                             static_cast<uint32_t>(out.cols()), op, s};
    rt::BufferView vo = out.rowView(r0, n);
    rt::BufferView va = a ? a->rowView(r0, n) : vo;
    rt::BufferView vb = b ? b->rowView(r0, n) : va;
    const uint64_t groups = (params.count4 + kWorkgroup - 1) / kWorkgroup;
    stream.dispatchLinear(p, {va, vb, vo}, &params, groups, label);
  }
}

}  // namespace

void fill(rt::Stream& stream, Tensor& out, float value) {
  requireDefined("fill", out, "output");
  run(stream, kFill, nullptr, nullptr, out, value, "fill");
}

void copy(rt::Stream& stream, const Tensor& in, Tensor& out) {
  requireSameShape("copy", in, out);
  stream.copy(in.view(), out.view());
}

void add(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& out) {
  requireSameShape("add", a, b);
  requireSameShape("add", a, out);
  run(stream, kAdd, &a, &b, out, 0.0f, "add");
}

void scale(rt::Stream& stream, const Tensor& a, float s, Tensor& out) {
  requireSameShape("scale", a, out);
  run(stream, kScale, &a, nullptr, out, s, "scale");
}

void axpy(rt::Stream& stream, float s, const Tensor& x, Tensor& y) {
  requireSameShape("axpy", x, y);
  run(stream, kAxpy, &x, nullptr, y, s, "axpy");
}

std::vector<float> addReference(const std::vector<float>& a, const std::vector<float>& b) {
  std::vector<float> out(a.size());
  for (size_t i = 0; i < a.size(); ++i) out[i] = static_cast<float>(double(a[i]) + double(b[i]));
  return out;
}

std::vector<float> scaleReference(const std::vector<float>& a, float s) {
  std::vector<float> out(a.size());
  for (size_t i = 0; i < a.size(); ++i) out[i] = static_cast<float>(double(s) * double(a[i]));
  return out;
}

std::vector<float> axpyReference(float s, const std::vector<float>& x, const std::vector<float>& y) {
  std::vector<float> out(y.size());
  for (size_t i = 0; i < y.size(); ++i) out[i] = static_cast<float>(double(y[i]) + double(s) * double(x[i]));
  return out;
}

}  // namespace lightloc::ops
