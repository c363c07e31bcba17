// Launchers for shaders/l2norm.comp (row-chunked to respect binding limits) and the references.
#include "ops/l2norm.h"
#include "ops/launch_limits.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace lightloc::ops {

namespace {

// Mirrors `L2NormParams` in shaders/l2norm.comp.
struct L2NormParams {
  uint32_t rows, stride4;
  float eps;
};
static_assert(sizeof(L2NormParams) == 12, "must match shaders/l2norm.comp");

void checkEps(const char* op, float eps) {
  if (!(eps > 0.0f) || !std::isfinite(eps)) throw InputError(std::string(op) + ": eps must be finite and > 0");
}

void run(rt::Stream& stream, bool backward, const Tensor& x, const Tensor* dy, Tensor& out, float eps) {
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  std::vector<K> kinds =
      backward ? std::vector<K>{K::TexelVec4, K::TexelVec4, K::Storage} : std::vector<K>{K::TexelVec4, K::Storage};
  const rt::Pipeline& pipe =
      ctx.pipelines().get({backward ? "l2norm_backward" : "l2norm_forward", kinds, sizeof(L2NormParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    L2NormParams params{static_cast<uint32_t>(n), static_cast<uint32_t>(out.stride() / 4), eps};
    std::vector<rt::BufferView> views = {x.rowView(r0, n)};
    if (dy) views.push_back(dy->rowView(r0, n));
    views.push_back(out.rowView(r0, n));
    stream.dispatchLinear(pipe, views, &params, (n + kWorkgroup - 1) / kWorkgroup,
                          backward ? "l2norm_backward" : "l2norm");
  }
}

}  // namespace

void l2NormalizeForward(rt::Stream& stream, const Tensor& x, Tensor& y, float eps) {
  requireSameShape("l2NormalizeForward", x, y);
  checkEps("l2NormalizeForward", eps);
  run(stream, false, x, nullptr, y, eps);
}

void l2NormalizeBackward(rt::Stream& stream, const Tensor& x, const Tensor& dy, Tensor& dx, float eps) {
  requireSameShape("l2NormalizeBackward", x, dy);
  requireSameShape("l2NormalizeBackward", x, dx);
  checkEps("l2NormalizeBackward", eps);
  run(stream, true, x, &dy, dx, eps);
}

std::vector<float> l2NormalizeReference(const std::vector<float>& x, uint64_t rows, uint64_t cols, float eps) {
  std::vector<float> y(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    double sq = 0.0;
    for (uint64_t c = 0; c < cols; ++c) sq += double(x[r * cols + c]) * double(x[r * cols + c]);
    const double d = std::max(std::sqrt(sq), double(eps));
    for (uint64_t c = 0; c < cols; ++c) y[r * cols + c] = static_cast<float>(double(x[r * cols + c]) / d);
  }
  return y;
}

std::vector<float> l2NormalizeBackwardReference(const std::vector<float>& x, const std::vector<float>& dy,
                                                uint64_t rows, uint64_t cols, float eps) {
  std::vector<float> dx(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    double sq = 0.0, xdy = 0.0;
    for (uint64_t c = 0; c < cols; ++c) {
      sq += double(x[r * cols + c]) * double(x[r * cols + c]);
      xdy += double(x[r * cols + c]) * double(dy[r * cols + c]);
    }
    const double n = std::sqrt(sq);
    for (uint64_t c = 0; c < cols; ++c) {
      const size_t i = r * cols + c;
      dx[i] = static_cast<float>(n > eps ? double(dy[i]) / n - double(x[i]) * xdy / (n * n * n) : double(dy[i]) / eps);
    }
  }
  return dx;
}

}  // namespace lightloc::ops
