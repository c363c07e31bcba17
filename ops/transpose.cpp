// Launcher for shaders/transpose.comp.
#include "ops/transpose.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

namespace lightloc::ops {

namespace {
// Mirrors `TransposeParams` in shaders/transpose.comp.
struct TransposeParams {
  uint32_t rows, cols, in_stride4, out_stride4;
};
static_assert(sizeof(TransposeParams) == 16, "must match shaders/transpose.comp");
}  // namespace

void transpose(rt::Stream& stream, const Tensor& in, Tensor& out) {
  requireDefined("transpose", in, "input");
  requireDefined("transpose", out, "output");
  if (out.rows() != in.cols() || out.cols() != in.rows()) {
    throw Error("transpose: output " + describe(out) + " must be the transpose of " + describe(in));
  }
  if (in.rows() == 0 || in.cols() == 0) return;
  rt::Context& ctx = in.context();
  using K = rt::BindingKind;
  const rt::Pipeline& p =
      ctx.pipelines().get({"transpose", {K::TexelVec4, K::Storage}, sizeof(TransposeParams), {kWorkgroup}});
  TransposeParams params{static_cast<uint32_t>(in.rows()), static_cast<uint32_t>(in.cols()),
                         static_cast<uint32_t>(in.stride() / 4), static_cast<uint32_t>(out.stride() / 4)};
  const uint64_t blocks = ((in.rows() + 3) / 4) * ((in.cols() + 3) / 4);
  stream.dispatchLinear(p, {in.view(), out.view()}, &params, (blocks + kWorkgroup - 1) / kWorkgroup, "transpose");
}

std::vector<float> transposeReference(const std::vector<float>& in, uint64_t rows, uint64_t cols) {
  std::vector<float> out(rows * cols);
  for (uint64_t r = 0; r < rows; ++r)
    for (uint64_t c = 0; c < cols; ++c) out[c * rows + r] = in[r * cols + c];
  return out;
}

}  // namespace lightloc::ops
