// Launcher for shaders/noise.comp (row-chunked to respect binding limits) and its CPU reference.
#include "ops/noise.h"
#include "ops/launch_limits.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>

namespace lightloc::ops {

namespace {

// Mirrors `NoiseParams` in shaders/noise.comp.
struct NoiseParams {
  uint32_t count4, stride4, cols, row0, noisy_cols;
  float sigma;
  uint32_t stream, purpose;
};
static_assert(sizeof(NoiseParams) == 32, "must match shaders/noise.comp");

}  // namespace

void addGaussianNoise(rt::Stream& stream, const Tensor& in, Tensor& out, const NoiseOptions& options) {
  requireSameShape("addGaussianNoise", in, out);
  requirePhiloxKey("addGaussianNoise", options.random.key);
  if (!(options.sigma >= 0.0f) || !std::isfinite(options.sigma)) {
    throw InputError("addGaussianNoise: sigma = " + std::to_string(options.sigma) + " must be finite and >= 0");
  }
  if (options.noisy_cols > in.cols()) {
    throw Error("addGaussianNoise: noisy_cols " + std::to_string(options.noisy_cols) + " exceeds the columns of " +
                describe(in));
  }
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe =
      ctx.pipelines().get({"noise", {K::TexelVec4, K::Uniform, K::Storage}, sizeof(NoiseParams), {kWorkgroup}});
  const uint64_t step = rowsPerDispatch(ctx, out.stride());
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    NoiseParams params{static_cast<uint32_t>(n * out.stride() / 4),
                       static_cast<uint32_t>(out.stride() / 4),
                       static_cast<uint32_t>(out.cols()),
                       static_cast<uint32_t>(options.first_row + r0),
                       static_cast<uint32_t>(options.noisy_cols),
                       options.sigma,
                       options.random.stream,
                       static_cast<uint32_t>(PhiloxPurpose::Noise)};
    stream.dispatchLinear(pipe, {in.rowView(r0, n), options.random.key->view(), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, "gaussian_noise");
  }
}

double gaussianNoiseDraw(PhiloxKey key, uint32_t stream, uint64_t row, uint64_t col) {
  const PhiloxCounter words = philoxTensorWords(key, row, col / 4, stream, PhiloxPurpose::Noise);
  const size_t pair = (col % 4) / 2 * 2;  // Box-Muller pairs: (w0, w1) and (w2, w3)
  const double radius = std::sqrt(-2.0 * std::log(1.0 - double(philoxUniform(words[pair]))));
  const double angle = 2.0 * std::numbers::pi * double(philoxUniform(words[pair + 1]));
  return col % 2 == 0 ? radius * std::cos(angle) : radius * std::sin(angle);
}

std::vector<float> gaussianNoiseReference(const std::vector<float>& in, uint64_t rows, uint64_t cols, PhiloxKey key,
                                          const NoiseOptions& options) {
  std::vector<float> out(in);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 0; c < std::min(options.noisy_cols, cols); ++c) {
      out[r * cols + c] = static_cast<float>(
          double(in[r * cols + c]) +
          double(options.sigma) * gaussianNoiseDraw(key, options.random.stream, options.first_row + r, c));
    }
  }
  return out;
}

}  // namespace lightloc::ops
