// Launcher for shaders/cross_entropy.comp (row pass + one-subgroup finish pass).
#include "ops/cross_entropy.h"

#include "ops/l1_loss.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <cmath>
#include <limits>
#include <memory>

namespace lightloc::ops {

namespace {

// Mirrors `CrossEntropyParams` in shaders/cross_entropy.comp.
struct CrossEntropyParams {
  uint32_t rows, cols, stride4, rows_per_invocation, partials, flags;
  float smoothing;
};
static_assert(sizeof(CrossEntropyParams) == 28, "must match shaders/cross_entropy.comp");

constexpr uint64_t kPartialBytes = 8;  // struct Partial { float loss; uint correct; }

void requireScalar(const Tensor& t, DType dtype, const char* role) {
  requireDefined("crossEntropy", t, role);
  if (t.rows() != 1 || t.cols() != 1 || t.dtype() != dtype) {
    throw Error(std::string("crossEntropy: ") + role + " " + describe(t) + " must be a 1 x 1 " +
                (dtype == DType::I32 ? "I32" : "F32") + " tensor");
  }
}

}  // namespace

void crossEntropy(rt::Stream& stream, const Tensor& logits, const Tensor& labels, float label_smoothing, Tensor& loss,
                  Tensor& correct, Tensor* grad_logits) {
  requireDefined("crossEntropy", logits, "logits");
  requireDefined("crossEntropy", labels, "labels");
  if (logits.cols() == 0 || logits.dtype() != DType::F32) {
    throw Error("crossEntropy: logits " + describe(logits) + " must be F32 with at least one class");
  }
  if (labels.rows() != 1 || labels.cols() != logits.rows() || labels.dtype() != DType::I32) {
    throw Error("crossEntropy: labels " + describe(labels) + " must be I32 1 x " + std::to_string(logits.rows()) +
                " for logits " + describe(logits));
  }
  if (!(label_smoothing >= 0.0f && label_smoothing <= 1.0f)) {
    throw Error("crossEntropy: label_smoothing " + std::to_string(label_smoothing) + " is outside [0, 1]");
  }
  requireScalar(loss, DType::F32, "loss");
  requireScalar(correct, DType::I32, "correct");
  if (grad_logits) requireSameShape("crossEntropy", logits, *grad_logits);
  if (logits.rows() > UINT32_MAX) throw Error("crossEntropy: " + describe(logits) + " has more than 2^32 rows");
  if (logits.rows() == 0) {
    stream.fill(loss.view(), 0);
    stream.fill(correct.view(), 0);
    return;
  }
  rt::Context& ctx = logits.context();
  using K = rt::BindingKind;
  const rt::Pipeline& rows_pass = ctx.pipelines().get({"cross_entropy_rows",
                                                       {K::TexelVec4, K::TexelInt, K::Storage, K::Storage},
                                                       sizeof(CrossEntropyParams),
                                                       {kWorkgroup}});
  const uint32_t sg = ctx.limits().subgroup_size;
  const rt::Pipeline& finish = ctx.pipelines().get(
      {"cross_entropy_finish", {K::Storage, K::Storage, K::Storage}, sizeof(CrossEntropyParams), {sg}});
  // Per row: the argmax loop over the classes and two loops over their vec4s.
  const uint64_t iterations_per_row = logits.cols() + 2 * logits.stride() / 4 + 1;
  if (iterations_per_row > kLossLoopBudget) {
    throw Error("crossEntropy: logits " + describe(logits) + " have more classes than one invocation can loop over");
  }
  const uint64_t per = lossRowsPerInvocation(logits.rows(), iterations_per_row);
  const uint64_t partials = (logits.rows() + per - 1) / per;
  if ((partials + sg - 1) / sg > kLossLoopBudget) {
    throw Error("crossEntropy: logits " + describe(logits) + " have too many rows");
  }
  auto scratch = std::make_shared<rt::Buffer>(ctx, partials * kPartialBytes, logits.name() + ".ce_partials");
  const rt::BufferView partial_view{scratch, 0, partials * kPartialBytes};
  CrossEntropyParams params{static_cast<uint32_t>(logits.rows()),
                            static_cast<uint32_t>(logits.cols()),
                            static_cast<uint32_t>(logits.stride() / 4),
                            static_cast<uint32_t>(per),
                            static_cast<uint32_t>(partials),
                            grad_logits ? 1u : 0u,
                            label_smoothing};
  // Without a gradient the partials buffer stands in for the unused binding (never written as such).
  const rt::BufferView grad_view = grad_logits ? grad_logits->view() : partial_view;
  stream.dispatchLinear(rows_pass, {logits.view(), labels.view(), grad_view, partial_view}, &params,
                        (partials + kWorkgroup - 1) / kWorkgroup, "cross_entropy_rows");
  stream.dispatch(finish, {partial_view, loss.view(), correct.view()}, &params, 1, 1, "cross_entropy_finish");
}

CrossEntropyResult crossEntropyReference(const std::vector<float>& logits, uint64_t rows, uint64_t cols,
                                         const std::vector<int32_t>& labels, double eps) {
  CrossEntropyResult r;
  r.grad.assign(rows * cols, 0.0f);
  double total = 0.0;
  for (uint64_t i = 0; i < rows; ++i) {
    const float* z = &logits[i * cols];
    uint64_t arg = 0;
    for (uint64_t c = 1; c < cols; ++c) arg = z[c] > z[arg] ? c : arg;
    double sum_exp = 0.0, sum_z = 0.0;
    for (uint64_t c = 0; c < cols; ++c) {
      sum_exp += std::exp(double(z[c]) - z[arg]);
      sum_z += z[c];
    }
    const double lse = z[arg] + std::log(sum_exp);
    const int32_t y = labels[i];
    if (y < 0 || static_cast<uint64_t>(y) >= cols) {
      total = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    total += (1.0 - eps) * (lse - z[y]) + eps * (lse - sum_z / double(cols));
    r.correct += arg == static_cast<uint64_t>(y);
    for (uint64_t c = 0; c < cols; ++c) {
      const double target = eps / double(cols) + (c == static_cast<uint64_t>(y) ? 1.0 - eps : 0.0);
      r.grad[i * cols + c] = static_cast<float>((std::exp(double(z[c]) - lse) - target) / double(rows));
    }
  }
  r.loss = rows ? total / double(rows) : 0.0;
  return r;
}

}  // namespace lightloc::ops
