// Launcher for shaders/l1_loss.comp (row pass + one-subgroup finish pass).
#include "ops/l1_loss.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <cmath>
#include <memory>

namespace lightloc::ops {

namespace {

// Mirrors `L1LossParams` in shaders/l1_loss.comp.
struct L1LossParams {
  uint32_t rows, cols, stride4, rows_per_invocation, partials, flags;
};
static_assert(sizeof(L1LossParams) == 24, "must match shaders/l1_loss.comp");

void requireVector(const char* op, const Tensor& t, uint64_t n, const char* role) {
  requireDefined(op, t, role);
  if (t.rows() != 1 || t.cols() != n || t.dtype() != DType::F32) {
    throw Error(std::string(op) + ": " + role + " " + describe(t) + " must be F32 1 x " + std::to_string(n));
  }
}

}  // namespace

void l1Loss(rt::Stream& stream, const Tensor& pred, const Tensor& target, Tensor& row_loss, Tensor& mean_loss,
            Tensor* grad_pred) {
  const char* op = "l1Loss";
  requireSameShape(op, pred, target);
  requireVector(op, row_loss, pred.rows(), "row_loss");
  requireVector(op, mean_loss, 1, "mean_loss");
  if (grad_pred) requireSameShape(op, pred, *grad_pred);
  if (pred.rows() > UINT32_MAX) throw Error("l1Loss: " + describe(pred) + " has more than 2^32 rows");
  if (pred.rows() == 0) {
    stream.fill(mean_loss.view(), 0);
    return;
  }
  rt::Context& ctx = pred.context();
  using K = rt::BindingKind;
  const rt::Pipeline& rows_pass = ctx.pipelines().get({"l1_loss_rows",
                                                       {K::TexelVec4, K::TexelVec4, K::Storage, K::Storage, K::Storage},
                                                       sizeof(L1LossParams),
                                                       {kWorkgroup}});
  const uint32_t sg = ctx.limits().subgroup_size;
  const rt::Pipeline& finish =
      ctx.pipelines().get({"l1_loss_finish", {K::Storage, K::Storage}, sizeof(L1LossParams), {sg}});
  const uint64_t per = lossRowsPerInvocation(pred.rows(), pred.stride() / 4 + 1);
  const uint64_t partials = (pred.rows() + per - 1) / per;
  if ((partials + sg - 1) / sg > kLossLoopBudget) throw Error("l1Loss: " + describe(pred) + " has too many rows");
  auto scratch = std::make_shared<rt::Buffer>(ctx, partials * 4, pred.name() + ".l1_partials");
  const rt::BufferView partial_view{scratch, 0, partials * 4};
  L1LossParams params{static_cast<uint32_t>(pred.rows()),       static_cast<uint32_t>(pred.cols()),
                      static_cast<uint32_t>(pred.stride() / 4), static_cast<uint32_t>(per),
                      static_cast<uint32_t>(partials),          grad_pred ? 1u : 0u};
  // Without a gradient the row-loss tensor stands in for the unused binding (never written as such).
  const rt::BufferView grad_view = grad_pred ? grad_pred->view() : row_loss.view();
  stream.dispatchLinear(rows_pass, {pred.view(), target.view(), row_loss.view(), grad_view, partial_view}, &params,
                        (partials + kWorkgroup - 1) / kWorkgroup, "l1_loss_rows");
  stream.dispatch(finish, {partial_view, mean_loss.view()}, &params, 1, 1, "l1_loss_finish");
}

L1LossResult l1LossReference(const std::vector<float>& pred, const std::vector<float>& target, uint64_t rows,
                             uint64_t cols) {
  L1LossResult r;
  r.row_loss.resize(rows);
  r.grad.resize(rows * cols);
  double total = 0.0;
  for (uint64_t i = 0; i < rows; ++i) {
    double l = 0.0;
    for (uint64_t c = 0; c < cols; ++c) {
      const double d = double(pred[i * cols + c]) - double(target[i * cols + c]);
      l += std::abs(d);
      r.grad[i * cols + c] = static_cast<float>((d > 0 ? 1.0 : d < 0 ? -1.0 : 0.0) / double(rows));
    }
    r.row_loss[i] = static_cast<float>(l);
    total += l;
  }
  r.mean = rows ? total / double(rows) : 0.0;
  return r;
}

}  // namespace lightloc::ops
