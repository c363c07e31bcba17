// Launchers for shaders/film.comp (row-chunked to respect binding limits) and the references.
#include "ops/film.h"
#include "ops/launch_limits.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <string>

namespace lightloc::ops {

namespace {

// Mirrors `FilmParams` in shaders/film.comp.
struct FilmParams {
  uint32_t count, out_stride, cols, a_stride, b_stride, op;
};
static_assert(sizeof(FilmParams) == 24, "must match shaders/film.comp");

enum FilmOp : uint32_t { kForward = 0, kInputGrad = 1, kModulationGrad = 2 };

// Records out = op(a, b) in row chunks that keep every binding (the widest is 2C) within limits.
void run(rt::Stream& stream, FilmOp op, const Tensor& a, const Tensor& b, uint64_t cols, Tensor& out,
         const char* label) {
  if (out.rows() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& pipe =
      ctx.pipelines().get({"film", {K::TexelFloat, K::TexelFloat, K::Storage}, sizeof(FilmParams), {kWorkgroup}});
  const uint64_t widest = std::max({a.stride(), b.stride(), out.stride()});
  const uint64_t step = rowsPerDispatch(ctx, widest, 4);
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    FilmParams params{
        static_cast<uint32_t>(n * out.stride()), static_cast<uint32_t>(out.stride()), static_cast<uint32_t>(cols),
        static_cast<uint32_t>(a.stride()),       static_cast<uint32_t>(b.stride()),   op};
    stream.dispatchLinear(pipe, {a.rowView(r0, n), b.rowView(r0, n), out.rowView(r0, n)}, &params,
                          (params.count + kWorkgroup - 1) / kWorkgroup, label);
  }
}

// Throws unless x is rows x C and gb is rows x 2C with C > 0.
void requireFilmShapes(const char* op, const Tensor& x, const Tensor& gb) {
  requireDefined(op, x, "input");
  requireDefined(op, gb, "modulation");
  if (x.cols() == 0 || gb.rows() != x.rows() || gb.cols() != 2 * x.cols()) {
    throw Error(std::string(op) + ": modulation " + describe(gb) + " must be rows x 2C for input " + describe(x));
  }
}

}  // namespace

void filmForward(rt::Stream& stream, const Tensor& x, const Tensor& gb, Tensor& y) {
  requireFilmShapes("filmForward", x, gb);
  requireSameShape("filmForward", x, y);
  run(stream, kForward, x, gb, x.cols(), y, "film_forward");
}

void filmBackward(rt::Stream& stream, const Tensor& dy, const Tensor& x, const Tensor& gb, Tensor* dx, Tensor* dgb) {
  requireFilmShapes("filmBackward", x, gb);
  requireSameShape("filmBackward", dy, x);
  if (dx) {
    requireSameShape("filmBackward", x, *dx);
    run(stream, kInputGrad, dy, gb, x.cols(), *dx, "film_input_grad");
  }
  if (dgb) {
    requireSameShape("filmBackward", gb, *dgb);
    run(stream, kModulationGrad, dy, x, x.cols(), *dgb, "film_modulation_grad");
  }
}

std::vector<float> filmReference(const std::vector<float>& x, const std::vector<float>& gb, uint64_t rows,
                                 uint64_t cols) {
  std::vector<float> y(rows * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 0; c < cols; ++c) {
      const double gamma = gb[r * 2 * cols + c], beta = gb[r * 2 * cols + cols + c];
      y[r * cols + c] = static_cast<float>(double(x[r * cols + c]) * (1.0 + gamma) + beta);
    }
  }
  return y;
}

FilmGradients filmBackwardReference(const std::vector<float>& dy, const std::vector<float>& x,
                                    const std::vector<float>& gb, uint64_t rows, uint64_t cols) {
  FilmGradients g;
  g.dx.resize(rows * cols);
  g.dgb.resize(rows * 2 * cols);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 0; c < cols; ++c) {
      const double d = dy[r * cols + c];
      g.dx[r * cols + c] = static_cast<float>(d * (1.0 + double(gb[r * 2 * cols + c])));
      g.dgb[r * 2 * cols + c] = static_cast<float>(d * double(x[r * cols + c]));
      g.dgb[r * 2 * cols + cols + c] = static_cast<float>(d);
    }
  }
  return g;
}

}  // namespace lightloc::ops
