// Launcher for shaders/dropout.comp (row-chunked to respect binding limits) and its CPU reference.
#include "ops/dropout.h"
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

// Mirrors `DropoutParams` in shaders/dropout.comp.
struct DropoutParams {
  uint32_t count4, stride4, cols, row0, threshold;
  float scale;
  uint32_t stream, purpose;
};
static_assert(sizeof(DropoutParams) == 32, "must match shaders/dropout.comp");

void checkProbability(float p) {
  if (!(p >= 0.0f && p < 1.0f)) {
    throw InputError("dropout: probability p = " + std::to_string(p) + " must be in [0, 1)");
  }
}

void run(rt::Stream& stream, const Tensor& in, Tensor& out, const DropoutOptions& options, const char* op) {
  requireSameShape(op, in, out);
  requirePhiloxKey(op, options.random.key);
  checkProbability(options.p);
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe =
      ctx.pipelines().get({"dropout", {K::TexelVec4, K::Uniform, K::Storage}, sizeof(DropoutParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    DropoutParams params{static_cast<uint32_t>(n * out.stride() / 4),
                         static_cast<uint32_t>(out.stride() / 4),
                         static_cast<uint32_t>(out.cols()),
                         static_cast<uint32_t>(r0),
                         dropoutThreshold(options.p),
                         1.0f / (1.0f - options.p),
                         options.random.stream,
                         static_cast<uint32_t>(PhiloxPurpose::Dropout)};
    stream.dispatchLinear(pipe, {in.rowView(r0, n), options.random.key->view(), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, op);
  }
}

}  // namespace

void dropoutForward(rt::Stream& stream, const Tensor& in, Tensor& out, const DropoutOptions& options) {
  run(stream, in, out, options, "dropout");
}

void dropoutBackward(rt::Stream& stream, const Tensor& dy, Tensor& dx, const DropoutOptions& options) {
  run(stream, dy, dx, options, "dropout_backward");
}

uint32_t dropoutThreshold(float p) {
  checkProbability(p);
  const double scaled = std::round(double(p) * 4294967296.0);  // p < 1, so at most 2^32 after rounding
  return scaled >= 4294967295.0 ? 0xFFFFFFFFu : static_cast<uint32_t>(scaled);
}

bool dropoutKeeps(PhiloxKey key, uint32_t stream, float p, uint64_t row, uint64_t col) {
  return philoxTensorWord(key, row, col, stream, PhiloxPurpose::Dropout) >= dropoutThreshold(p);
}

std::vector<float> dropoutReference(const std::vector<float>& in, uint64_t rows, uint64_t cols, PhiloxKey key,
                                    uint32_t stream, float p) {
  const uint32_t threshold = dropoutThreshold(p);
  const float scale = 1.0f / (1.0f - p);
  std::vector<float> out(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 0; c < cols; ++c) {
      const bool keep = philoxTensorWord(key, r, c, stream, PhiloxPurpose::Dropout) >= threshold;
      out[r * cols + c] = keep ? in[r * cols + c] * scale : 0.0f;
    }
  }
  return out;
}

}  // namespace lightloc::ops
