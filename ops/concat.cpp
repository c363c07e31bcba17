// Launchers for shaders/concat.comp (row-chunked to respect binding limits) and the reference.
#include "ops/concat.h"
#include "ops/launch_limits.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <string>

namespace lightloc::ops {

namespace {

// Mirrors `ConcatParams` in shaders/concat.comp.
struct ConcatParams {
  uint32_t count4, stride4, out_cols, a_stride, a_cols, b_stride;
};
static_assert(sizeof(ConcatParams) == 24, "must match shaders/concat.comp");

}  // namespace

void concatColumns(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& out) {
  requireDefined("concatColumns", a, "left");
  requireDefined("concatColumns", b, "right");
  requireDefined("concatColumns", out, "output");
  if (a.rows() != b.rows() || out.rows() != a.rows() || out.cols() != a.cols() + b.cols()) {
    throw Error("concatColumns: " + describe(out) + " must be [" + describe(a) + " | " + describe(b) + "]");
  }
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe = ctx.pipelines().get(
      {"concat_join", {K::TexelFloat, K::TexelFloat, K::Storage}, sizeof(ConcatParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride(), 4);
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    ConcatParams params{static_cast<uint32_t>(n * out.stride() / 4),
                        static_cast<uint32_t>(out.stride() / 4),
                        static_cast<uint32_t>(out.cols()),
                        static_cast<uint32_t>(a.stride()),
                        static_cast<uint32_t>(a.cols()),
                        static_cast<uint32_t>(b.stride())};
    // An input with no columns still binds: its rows are never read.
    const Tensor& left = a.cols() ? a : b;
    const Tensor& right = b.cols() ? b : a;
    stream.dispatchLinear(pipe, {left.rowView(r0, n), right.rowView(r0, n), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, "concat_columns");
  }
}

void sliceColumns(rt::Stream& stream, const Tensor& in, uint64_t first_col, Tensor& out) {
  requireDefined("sliceColumns", in, "input");
  requireDefined("sliceColumns", out, "output");
  if (out.rows() != in.rows() || first_col + out.cols() > in.cols()) {
    throw Error("sliceColumns: " + describe(out) + " is not a slice of " + describe(in) + " from column " +
                std::to_string(first_col));
  }
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe =
      ctx.pipelines().get({"concat_slice", {K::TexelFloat, K::Storage}, sizeof(ConcatParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, in.stride(), 4);
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    ConcatParams params{static_cast<uint32_t>(n * out.stride() / 4),
                        static_cast<uint32_t>(out.stride() / 4),
                        static_cast<uint32_t>(out.cols()),
                        static_cast<uint32_t>(in.stride()),
                        static_cast<uint32_t>(first_col),
                        0};
    stream.dispatchLinear(pipe, {in.rowView(r0, n), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, "slice_columns");
  }
}

void splitColumns(rt::Stream& stream, const Tensor& in, Tensor* left, Tensor* right) {
  if (!left && !right) return;
  requireDefined("splitColumns", in, "input");
  const uint64_t left_cols = left ? left->cols() : in.cols() - std::min(in.cols(), right->cols());
  const uint64_t right_cols = right ? right->cols() : in.cols() - left_cols;
  if (left_cols + right_cols != in.cols()) {
    throw Error("splitColumns: " + std::to_string(left_cols) + " + " + std::to_string(right_cols) +
                " columns do not split " + describe(in));
  }
  if (left) sliceColumns(stream, in, 0, *left);
  if (right) sliceColumns(stream, in, left_cols, *right);
}

std::vector<float> concatReference(const std::vector<float>& a, const std::vector<float>& b, uint64_t rows,
                                   uint64_t a_cols, uint64_t b_cols) {
  std::vector<float> out;
  out.reserve(rows * (a_cols + b_cols));
  for (uint64_t r = 0; r < rows; ++r) {
    out.insert(out.end(), a.begin() + r * a_cols, a.begin() + (r + 1) * a_cols);
    out.insert(out.end(), b.begin() + r * b_cols, b.begin() + (r + 1) * b_cols);
  }
  return out;
}

}  // namespace lightloc::ops
