// Launchers for shaders/reduce_cols.comp and shaders/reduce_rows.comp. Column sums run as a tree:
// each pass sums fixed chunks of rows into partial rows, until one row is left.
#include "ops/reduce.h"

#include "ops/elementwise.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>

namespace lightloc::ops {

namespace {

// Mirrors `ReduceColsParams` in shaders/reduce_cols.comp.
struct ReduceColsParams {
  uint32_t rows, stride4, rows_per_chunk;
};
static_assert(sizeof(ReduceColsParams) == 12, "must match shaders/reduce_cols.comp");

// Mirrors `ReduceRowsParams` in shaders/reduce_rows.comp.
struct ReduceRowsParams {
  uint32_t rows, stride4, cols;
};
static_assert(sizeof(ReduceRowsParams) == 12, "must match shaders/reduce_rows.comp");

constexpr uint32_t kRowsPerChunk = 256;

}  // namespace

void sumColumns(rt::Stream& stream, const Tensor& in, Tensor& out) {
  requireDefined("sumColumns", in, "input");
  requireDefined("sumColumns", out, "output");
  if (out.rows() != 1 || out.cols() != in.cols()) {
    throw Error("sumColumns: output " + describe(out) + " must be 1 x " + std::to_string(in.cols()) + " for input " +
                describe(in));
  }
  rt::Context& ctx = in.context();
  if (in.rows() == 0) {
    fill(stream, out, 0.0f);
    return;
  }
  using K = rt::BindingKind;
  const rt::Pipeline& p =
      ctx.pipelines().get({"reduce_cols", {K::TexelVec4, K::Storage}, sizeof(ReduceColsParams), {kWorkgroup}});
  const uint64_t stride4 = in.stride() / 4;
  const uint64_t groups_x = (stride4 + kWorkgroup - 1) / kWorkgroup;
  Tensor current = in;  // shares the buffer
  while (true) {
    const uint64_t chunks = (current.rows() + kRowsPerChunk - 1) / kRowsPerChunk;
    Tensor target = chunks == 1 ? out : Tensor(ctx, in.name() + ".colsum_partial", chunks, in.cols());
    ReduceColsParams params{static_cast<uint32_t>(current.rows()), static_cast<uint32_t>(stride4), kRowsPerChunk};
    stream.dispatch(p, {current.view(), target.view()}, &params, groups_x, chunks, "sum_columns");
    if (chunks == 1) break;
    current = target;
  }
}

void sumRows(rt::Stream& stream, const Tensor& in, Tensor& out) {
  requireDefined("sumRows", in, "input");
  requireDefined("sumRows", out, "output");
  if (out.rows() != 1 || out.cols() != in.rows()) {
    throw Error("sumRows: output " + describe(out) + " must be 1 x " + std::to_string(in.rows()) + " for input " +
                describe(in));
  }
  if (in.rows() == 0) return;
  rt::Context& ctx = in.context();
  using K = rt::BindingKind;
  const rt::Pipeline& p =
      ctx.pipelines().get({"reduce_rows", {K::TexelVec4, K::Storage}, sizeof(ReduceRowsParams), {kWorkgroup}});
  ReduceRowsParams params{static_cast<uint32_t>(in.rows()), static_cast<uint32_t>(in.stride() / 4),
                          static_cast<uint32_t>(in.cols())};
  stream.dispatchLinear(p, {in.view(), out.view()}, &params, (in.rows() + kWorkgroup - 1) / kWorkgroup, "sum_rows");
}

std::vector<float> sumColumnsReference(const std::vector<float>& in, size_t rows, size_t cols) {
  std::vector<double> acc(cols, 0.0);
  for (size_t r = 0; r < rows; ++r)
    for (size_t c = 0; c < cols; ++c) acc[c] += in[r * cols + c];
  return std::vector<float>(acc.begin(), acc.end());
}

std::vector<float> sumRowsReference(const std::vector<float>& in, size_t rows, size_t cols) {
  std::vector<float> out(rows);
  for (size_t r = 0; r < rows; ++r) {
    double acc = 0.0;
    for (size_t c = 0; c < cols; ++c) acc += in[r * cols + c];
    out[r] = static_cast<float>(acc);
  }
  return out;
}

}  // namespace lightloc::ops
