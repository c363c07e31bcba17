// BatchNorm1d launchers: two-pass column statistics (chunk partials by shaders/batchnorm_reduce.comp,
// then ops/reduce.h's tree), shaders/batchnorm_finalize.comp for the per-feature numbers,
// shaders/batchnorm_apply.comp for the elementwise passes, shaders/batchnorm_fold.comp; references.
#include "ops/batchnorm.h"
#include "ops/launch_limits.h"

#include "ops/elementwise.h"
#include "ops/reduce.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <cmath>
#include <memory>

namespace lightloc::ops {

namespace {

// Mirrors `BatchNormReduceParams` in shaders/batchnorm_reduce.comp.
struct ReduceParams {
  uint32_t rows, stride4, rows_per_chunk;
  float inv_count;
};
static_assert(sizeof(ReduceParams) == 16, "must match shaders/batchnorm_reduce.comp");

// Mirrors `BatchNormFinalizeParams` in shaders/batchnorm_finalize.comp.
struct FinalizeParams {
  uint32_t stride4, cols;
  float count, momentum, eps;
  uint32_t training;
};
static_assert(sizeof(FinalizeParams) == 24, "must match shaders/batchnorm_finalize.comp");

// Mirrors `BatchNormApplyParams` in shaders/batchnorm_apply.comp.
struct ApplyParams {
  uint32_t count4, stride4, cols, relu;
  float inv_count;
};
static_assert(sizeof(ApplyParams) == 20, "must match shaders/batchnorm_apply.comp");

// Mirrors `BatchNormFoldParams` in shaders/batchnorm_fold.comp.
struct FoldParams {
  uint32_t count4, stride4, part, has_bias;
  float eps;
};
static_assert(sizeof(FoldParams) == 20, "must match shaders/batchnorm_fold.comp");

constexpr uint32_t kRowsPerChunk = 256;  // as ops/reduce.cpp
using K = rt::BindingKind;

void requireVector(const char* op, const Tensor& t, uint64_t cols, const char* what) {
  requireDefined(op, t, what);
  if (t.rows() != 1 || t.cols() != cols) {
    throw Error(std::string(op) + ": " + what + " " + describe(t) + " must be 1 x " + std::to_string(cols));
  }
}

// Throws unless bn's vectors have `features` columns and its constants make sense.
void checkLayer(const char* op, const BatchNorm1d& bn, uint64_t features) {
  requireVector(op, bn.gamma, features, "gamma");
  requireVector(op, bn.beta, features, "beta");
  requireVector(op, bn.running_mean, features, "running mean");
  requireVector(op, bn.running_var, features, "running variance");
  if (!(bn.eps > 0.0f) || !(bn.momentum >= 0.0f && bn.momentum <= 1.0f)) {
    throw InputError(std::string(op) + ": eps must be > 0 and momentum in [0, 1] (BatchNorm of " + bn.gamma.name() +
                     ")");
  }
}

// Column sums of a per-row quantity: `shader` writes one partial row per kRowsPerChunk rows of
// each row chunk (row_inputs are chunked, whole_inputs bound whole), then sumColumns reduces the
// partials into each of `outs` (1 x C).
void columnSums(rt::Stream& stream, const char* shader, const std::vector<const Tensor*>& row_inputs,
                const std::vector<const Tensor*>& whole_inputs, const std::vector<Tensor*>& outs, float inv_count) {
  const Tensor& x = *row_inputs[0];
  rt::Context& ctx = x.context();
  std::vector<K> kinds(row_inputs.size() + whole_inputs.size(), K::TexelVec4);
  kinds.insert(kinds.end(), outs.size(), K::Storage);
  const rt::Pipeline& pipe = ctx.pipelines().get({shader, kinds, sizeof(ReduceParams), {kWorkgroup}});
  const uint64_t chunks = (x.rows() + kRowsPerChunk - 1) / kRowsPerChunk;
  std::vector<Tensor> partials;
  partials.reserve(outs.size());
  for (Tensor* out : outs) partials.emplace_back(ctx, out->name() + ".partial", chunks, x.cols());
  const uint64_t step = std::max<uint64_t>(rowsPerDispatch(ctx, x.stride()) / kRowsPerChunk, 1) * kRowsPerChunk;
  const uint64_t groups_x = (x.stride() / 4 + kWorkgroup - 1) / kWorkgroup;
  for (uint64_t r0 = 0; r0 < x.rows(); r0 += step) {
    const uint64_t n = std::min(step, x.rows() - r0);
    const uint64_t n_chunks = (n + kRowsPerChunk - 1) / kRowsPerChunk;
    ReduceParams params{static_cast<uint32_t>(n), static_cast<uint32_t>(x.stride() / 4), kRowsPerChunk, inv_count};
    std::vector<rt::BufferView> views;
    views.reserve(row_inputs.size() + whole_inputs.size() + partials.size());
    for (const Tensor* t : row_inputs) views.push_back(t->rowView(r0, n));
    for (const Tensor* t : whole_inputs) views.push_back(t->view());
    for (auto& partial : partials) views.push_back(partial.rowView(r0 / kRowsPerChunk, n_chunks));
    stream.dispatch(pipe, views, &params, groups_x, n_chunks, shader);
  }
  for (size_t i = 0; i < outs.size(); ++i) {
    sumColumns(stream, partials[i], *outs[i]);
  }
}

// Writes stats (4 x C) from the batch sums (training) or the running statistics (inference).
void finalize(rt::Stream& stream, const BatchNorm1d& bn, const Tensor* sum, const Tensor* sq_sum, uint64_t rows,
              bool training, Tensor& stats) {
  rt::Context& ctx = stats.context();
  const rt::Pipeline& pipe =
      ctx.pipelines().get({"batchnorm_finalize",
                           {K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage, K::Storage, K::Storage},
                           sizeof(FinalizeParams),
                           {kWorkgroup}});
  const uint64_t stride4 = stats.stride() / 4;
  FinalizeParams params{static_cast<uint32_t>(stride4),
                        static_cast<uint32_t>(stats.cols()),
                        float(rows),
                        bn.momentum,
                        bn.eps,
                        training ? 1u : 0u};
  const Tensor& s = sum ? *sum : bn.gamma;  // unread at inference
  const Tensor& q = sq_sum ? *sq_sum : bn.gamma;
  stream.dispatchLinear(pipe,
                        {s.view(), q.view(), bn.gamma.view(), bn.beta.view(), bn.running_mean.view(),
                         bn.running_var.view(), stats.view()},
                        &params, (stride4 + kWorkgroup - 1) / kWorkgroup, "batchnorm_finalize");
}

// The elementwise pass: y = BN(x) [ReLU] (dy == nullptr), or dx from dy and the gradient sums.
void apply(rt::Stream& stream, const Tensor& x, const Tensor& stats, const Tensor* dy, const Tensor* grad_sum,
           const Tensor* grad_dot, Tensor& out, bool relu) {
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  const bool backward = dy != nullptr;
  const std::vector<K> kinds =
      backward ? std::vector<K>{K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage}
               : std::vector<K>{K::TexelVec4, K::TexelVec4, K::Storage};
  const char* shader = backward ? "batchnorm_backward" : "batchnorm_forward";
  const rt::Pipeline& pipe = ctx.pipelines().get({shader, kinds, sizeof(ApplyParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    ApplyParams params{static_cast<uint32_t>(n * out.stride() / 4), static_cast<uint32_t>(out.stride() / 4),
                       static_cast<uint32_t>(out.cols()), relu ? 1u : 0u, 1.0f / float(out.rows())};
    std::vector<rt::BufferView> views = {x.rowView(r0, n), stats.view()};
    if (backward) views.insert(views.end(), {dy->rowView(r0, n), grad_sum->view(), grad_dot->view()});
    views.push_back(out.rowView(r0, n));
    stream.dispatchLinear(pipe, views, &params, (params.count4 + kWorkgroup - 1) / kWorkgroup, shader);
  }
}

}  // namespace

BatchNorm1d BatchNorm1d::create(rt::Context& context, const std::string& name, uint64_t features) {
  BatchNorm1d bn;
  bn.gamma = Tensor::fromHost(context, name + ".weight", 1, features, std::vector<float>(features, 1.0f));
  bn.beta = Tensor(context, name + ".bias", 1, features);
  bn.running_mean = Tensor(context, name + ".running_mean", 1, features);
  bn.running_var = Tensor::fromHost(context, name + ".running_var", 1, features, std::vector<float>(features, 1.0f));
  return bn;
}

void batchNormTrainForward(rt::Stream& stream, BatchNorm1d& bn, const Tensor& x, Tensor& y, BatchNormSaved& saved,
                           bool relu) {
  requireDefined("batchNormTrainForward", x, "input");
  checkLayer("batchNormTrainForward", bn, x.cols());
  requireSameShape("batchNormTrainForward", x, y);
  if (x.rows() < 2) {
    throw InputError("batchNormTrainForward: training needs more than 1 row per feature, got " + describe(x));
  }
  rt::Context& ctx = x.context();
  if (!saved.stats.defined() || saved.stats.rows() != 4 || saved.stats.cols() != x.cols()) {
    saved.stats = Tensor(ctx, bn.gamma.name() + ".saved_stats", 4, x.cols());
  }
  Tensor sum(ctx, bn.gamma.name() + ".batch_sum", 1, x.cols());
  Tensor sq_sum(ctx, bn.gamma.name() + ".batch_sq_sum", 1, x.cols());
  const float inv_count = 1.0f / float(x.rows());
  columnSums(stream, "batchnorm_sum", {&x}, {}, {&sum}, inv_count);
  columnSums(stream, "batchnorm_centered_squares", {&x}, {&sum}, {&sq_sum}, inv_count);
  finalize(stream, bn, &sum, &sq_sum, x.rows(), true, saved.stats);
  apply(stream, x, saved.stats, nullptr, nullptr, nullptr, y, relu);
}

void batchNormInferForward(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& x, Tensor& y, bool relu) {
  requireDefined("batchNormInferForward", x, "input");
  checkLayer("batchNormInferForward", bn, x.cols());
  requireSameShape("batchNormInferForward", x, y);
  if (x.rows() == 0) return;
  Tensor stats(x.context(), bn.gamma.name() + ".inference_stats", 4, x.cols());
  finalize(stream, bn, nullptr, nullptr, x.rows(), false, stats);
  apply(stream, x, stats, nullptr, nullptr, nullptr, y, relu);
}

void batchNormBackward(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& x, const BatchNormSaved& saved,
                       const Tensor& dy, const BatchNormGradients& grads) {
  requireDefined("batchNormBackward", x, "input");
  checkLayer("batchNormBackward", bn, x.cols());
  requireSameShape("batchNormBackward", x, dy);
  if (!saved.stats.defined() || saved.stats.rows() != 4 || saved.stats.cols() != x.cols()) {
    throw Error("batchNormBackward: saved statistics of " + bn.gamma.name() + " are missing or do not fit input " +
                describe(x));
  }
  if (grads.input) requireSameShape("batchNormBackward", x, *grads.input);
  if (grads.gamma) requireVector("batchNormBackward", *grads.gamma, x.cols(), "gamma gradient");
  if (grads.beta) requireVector("batchNormBackward", *grads.beta, x.cols(), "beta gradient");
  if (x.rows() == 0) return;
  rt::Context& ctx = x.context();
  // The batch's sum(dy) and sum(dy * xhat) are dbeta and dgamma, and dX needs them unaccumulated.
  Tensor grad_sum(ctx, bn.beta.name() + ".batch_grad", 1, x.cols());
  Tensor grad_dot(ctx, bn.gamma.name() + ".batch_grad", 1, x.cols());
  columnSums(stream, "batchnorm_grad_sums", {&x, &dy}, {&saved.stats}, {&grad_sum, &grad_dot}, 0.0f);
  if (grads.input) apply(stream, x, saved.stats, &dy, &grad_sum, &grad_dot, *grads.input, false);
  for (auto [target, batch] : {std::pair{grads.beta, &grad_sum}, std::pair{grads.gamma, &grad_dot}}) {
    if (!target) continue;
    if (grads.accumulate_params) {
      add(stream, *target, *batch, *target);
    } else {
      copy(stream, *batch, *target);
    }
  }
}

void foldBatchNorm(rt::Stream& stream, const BatchNorm1d& bn, const Tensor& weight, const Tensor* bias,
                   Tensor& folded_weight, Tensor& folded_bias) {
  requireDefined("foldBatchNorm", weight, "weight");
  const uint64_t out = weight.rows();
  checkLayer("foldBatchNorm", bn, out);
  requireSameShape("foldBatchNorm", weight, folded_weight);
  requireVector("foldBatchNorm", folded_bias, out, "folded bias");
  if (bias) requireVector("foldBatchNorm", *bias, out, "bias");
  if (out == 0) return;
  rt::Context& ctx = weight.context();
  const rt::Pipeline& pipe = ctx.pipelines().get(
      {"batchnorm_fold",
       {K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage, K::Storage},
       sizeof(FoldParams),
       {kWorkgroup}});
  const Tensor& b = bias ? *bias : bn.beta;  // unread without a bias
  for (uint32_t part : {0u, 1u}) {
    const uint64_t count4 = part == 0 ? weight.rows() * weight.stride() / 4 : folded_bias.stride() / 4;
    if (count4 == 0) continue;
    FoldParams params{static_cast<uint32_t>(count4), static_cast<uint32_t>(weight.stride() / 4), part, bias ? 1u : 0u,
                      bn.eps};
    stream.dispatchLinear(pipe,
                          {weight.view(), b.view(), bn.gamma.view(), bn.beta.view(), bn.running_mean.view(),
                           bn.running_var.view(), folded_weight.view(), folded_bias.view()},
                          &params, (count4 + kWorkgroup - 1) / kWorkgroup, "batchnorm_fold");
  }
}

std::vector<float> batchNormTrainReference(const std::vector<float>& x, uint64_t rows, uint64_t cols, BatchNormHost& bn,
                                           bool relu) {
  std::vector<float> y(rows * cols);
  for (uint64_t c = 0; c < cols; ++c) {
    double sum = 0.0, sq = 0.0;
    for (uint64_t r = 0; r < rows; ++r) sum += x[r * cols + c];
    const double mean = sum / double(rows);
    for (uint64_t r = 0; r < rows; ++r) sq += (x[r * cols + c] - mean) * (x[r * cols + c] - mean);
    const double invstd = 1.0 / std::sqrt(sq / double(rows) + double(bn.eps));
    for (uint64_t r = 0; r < rows; ++r) {
      const double v = (x[r * cols + c] - mean) * invstd * bn.gamma[c] + bn.beta[c];
      y[r * cols + c] = static_cast<float>(relu && v < 0.0 ? 0.0 : v);
    }
    const double m = bn.momentum;
    bn.running_mean[c] = static_cast<float>((1.0 - m) * bn.running_mean[c] + m * mean);
    bn.running_var[c] = static_cast<float>((1.0 - m) * bn.running_var[c] + m * sq / double(rows - 1));
  }
  return y;
}

std::vector<float> batchNormInferReference(const std::vector<float>& x, uint64_t rows, uint64_t cols,
                                           const BatchNormHost& bn, bool relu) {
  std::vector<float> y(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 0; c < cols; ++c) {
      const double v = (x[r * cols + c] - double(bn.running_mean[c])) /
                           std::sqrt(double(bn.running_var[c]) + double(bn.eps)) * bn.gamma[c] +
                       bn.beta[c];
      y[r * cols + c] = static_cast<float>(relu && v < 0.0 ? 0.0 : v);
    }
  }
  return y;
}

BatchNormHostGradients batchNormBackwardReference(const std::vector<float>& x, const std::vector<float>& dy,
                                                  uint64_t rows, uint64_t cols, const BatchNormHost& bn) {
  BatchNormHostGradients g{std::vector<float>(rows * cols), std::vector<float>(cols), std::vector<float>(cols)};
  for (uint64_t c = 0; c < cols; ++c) {
    double sum = 0.0, sq = 0.0;
    for (uint64_t r = 0; r < rows; ++r) sum += x[r * cols + c];
    const double mean = sum / double(rows);
    for (uint64_t r = 0; r < rows; ++r) sq += (x[r * cols + c] - mean) * (x[r * cols + c] - mean);
    const double invstd = 1.0 / std::sqrt(sq / double(rows) + double(bn.eps));
    double dbeta = 0.0, dgamma = 0.0;
    for (uint64_t r = 0; r < rows; ++r) {
      dbeta += dy[r * cols + c];
      dgamma += dy[r * cols + c] * (x[r * cols + c] - mean) * invstd;
    }
    for (uint64_t r = 0; r < rows; ++r) {
      const double xhat = (x[r * cols + c] - mean) * invstd;
      g.input[r * cols + c] = static_cast<float>(
          bn.gamma[c] * invstd * (dy[r * cols + c] - dbeta / double(rows) - xhat * dgamma / double(rows)));
    }
    g.gamma[c] = static_cast<float>(dgamma);
    g.beta[c] = static_cast<float>(dbeta);
  }
  return g;
}

}  // namespace lightloc::ops
