// GEMM launcher: shape checks, per-device tiles, C split over up to four storage bindings, and
// chunking over rows (NN, NT) or over the reduction (TN) only where operands exceed the limits.
// The subgroup family (shaders/gemm.comp) is here; the tiled family is ops/gemm_tiled.cpp.
#include "ops/gemm.h"

#include "ops/gemm_bindings.h"
#include "ops/gemm_tiled.h"
#include "ops/shape_check.h"
#include "ops/transpose.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>

namespace lightloc::ops {

namespace {

// Mirrors `GemmParams` in shaders/gemm.comp.
struct GemmParams {
  uint32_t m, n, k;
  uint32_t lda, ldb, ldc;
  uint32_t flags;
  uint32_t ldmask;
  uint32_t row0;  // first row of this dispatch (index into ASums)
};
static_assert(sizeof(GemmParams) == 36, "must match shaders/gemm.comp");

const char* shaderName(Transpose t) {
  switch (t) {
    case Transpose::NN: return "gemm_nn";
    case Transpose::NT: return "gemm_nt";
    default: return "gemm_tn";
  }
}

struct Dims {
  uint64_t m, n, k;
};

Dims checkShapes(Transpose t, const Tensor& a, const Tensor& b, const Tensor& c, const GemmEpilogue& e) {
  requireDefined("gemm", a, "A");
  requireDefined("gemm", b, "B");
  requireDefined("gemm", c, "C");
  Dims d{};
  uint64_t kb = 0;
  switch (t) {
    case Transpose::NN:
      d = {a.rows(), b.cols(), a.cols()};
      kb = b.rows();
      break;
    case Transpose::NT:
      d = {a.rows(), b.rows(), a.cols()};
      kb = b.cols();
      break;
    case Transpose::TN:
      d = {a.cols(), b.cols(), a.rows()};
      kb = b.rows();
      break;
  }
  const std::string what = std::string("gemm ") + transposeName(t) + ": ";
  if (kb != d.k) {
    throw Error(what + "inner dimensions differ: A " + describe(a) + ", B " + describe(b));
  }
  if (c.rows() != d.m || c.cols() != d.n) {
    throw Error(what + "C " + describe(c) + " must be " + std::to_string(d.m) + " x " + std::to_string(d.n));
  }
  if (e.bias && (e.bias->rows() != 1 || e.bias->cols() != d.n)) {
    throw Error(what + "bias " + describe(*e.bias) + " must be 1 x " + std::to_string(d.n));
  }
  if (e.mask && (e.mask->rows() != d.m || e.mask->cols() != d.n)) {
    throw Error(what + "mask " + describe(*e.mask) + " must be " + std::to_string(d.m) + " x " + std::to_string(d.n));
  }
  if (e.a_sums && (e.a_sums->rows() != 1 || e.a_sums->cols() != d.m)) {
    throw Error(what + "a_sums " + describe(*e.a_sums) + " must be 1 x " + std::to_string(d.m));
  }
  if (d.m > UINT32_MAX || d.n > UINT32_MAX || d.k > UINT32_MAX) throw Error(what + "dimension exceeds 2^32");
  return d;
}

// Bytes of scratch per chunk of the transposed TN path: at most the allocator's shared-block
// size, so the scratch is carved from warm, reused memory (fresh pages cost ~10 us each here).
constexpr uint64_t kTnScratchBytes = 32ull << 20;

// Reduction rows per chunk at most: the NN kernel slows down on long reductions once a
// workgroup's rows of A and B no longer stay in the core's cache (lavapipe, head weight gradient
// 537x1074: 97-99 GFLOP/s at 3,056 rows, 92 at 7,808, 57-66 at 15,620).
constexpr uint64_t kTnChunkRows = 4096;

// On CPU devices the NN kernel is ~2.5x faster than the TN kernel (tools/bench --sweep), and a
// transpose costs one memory pass: C = A^T B runs as transpose(A chunk) then NN, chunk by chunk.
// Rows of the reduction per chunk of the transposed path: the M x kc scratch must fit the scratch
// budget and a binding, and the NN kernel loops kc / 4 times.
uint64_t transposedChunkRows(const Dims& d, uint64_t limit_storage) {
  const uint64_t budget = std::min(kTnScratchBytes, limit_storage);
  const uint64_t kc = std::max<uint64_t>(budget / (4 * std::max<uint64_t>(d.m, 1)) / 4 * 4, 4);
  return std::min({kc, kTnChunkRows, 4 * kGemmMaxLoopIterations, paddedStride(d.k)});
}

// On lavapipe the transposed path wins at every reduction length measured, chunks included (head
// weight gradient 537x1074x65536: 75 GFLOP/s against 43 for the direct kernel); only a fused ReLU,
// which a chunked reduction cannot apply, keeps a long reduction on the direct kernel.
bool useTransposedTn(const rt::Context& ctx, const GemmOptions& o, const GemmEpilogue& e, const Dims& d,
                     uint64_t limit_storage) {
  if (o.tn_path != TnPath::Auto) return o.tn_path == TnPath::Transpose;
  return ctx.isLavapipe() && (!e.relu || d.k <= transposedChunkRows(d, limit_storage));
}

void gemmTnByTranspose(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& c, const GemmEpilogue& e,
                       const GemmOptions& options, const Dims& d, uint64_t limit_storage) {
  rt::Context& ctx = c.context();
  if (d.k == 0) {
    GemmOptions direct = options;
    direct.tn_path = TnPath::Direct;
    gemm(stream, Transpose::TN, a, b, c, e, direct);
    return;
  }
  const uint64_t kc = transposedChunkRows(d, limit_storage);
  if (d.k > kc && e.relu) throw Error("gemm TN: a chunked reduction cannot fuse ReLU; apply it separately");
  Tensor scratch(ctx, c.name() + ".tn_transposed", d.m, std::min(kc, d.k));
  GemmOptions nn = options;
  nn.tiles = {0, 0};
  for (uint64_t k0 = 0; k0 < d.k; k0 += kc) {
    const uint64_t rows = std::min(kc, d.k - k0);
    Tensor at = rows == scratch.cols() ? scratch : Tensor(ctx, c.name() + ".tn_transposed_tail", d.m, rows);
    transpose(stream, a.rowSlice(k0, rows), at);
    GemmEpilogue chunk = e;
    if (k0 > 0) chunk = {nullptr, false, true, e.mask, e.a_sums};  // bias and the caller's accumulate apply once
    gemm(stream, Transpose::NN, at, b.rowSlice(k0, rows), c, chunk, nn);
  }
}

// NT through B^T: on lavapipe the NN kernel is 18 % faster than NT at the head shapes (65536 x
// 1074 x 537 at 32 rows: 94 against 80 GFLOP/s) and the transpose is one pass over B, 1/M of the
// product's work. B^T must fit one texel binding (the direct kernel chunks what does not).
bool useTransposedNt(const rt::Context& ctx, const GemmOptions& o, const Dims& d, const Tensor& b,
                     const GemmBindingLimits& limits) {
  if (o.nt_path != GemmPath::Auto) return o.nt_path == GemmPath::Transpose;
  return ctx.isLavapipe() && d.m >= kNtTransposeMinRows && d.k * paddedStride(d.n) * 4 <= limits.texel &&
         b.bytes() <= limits.texel;
}

void gemmNtByTranspose(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& c, const GemmEpilogue& e,
                       const GemmOptions& options, const Dims& d) {
  Tensor bt(c.context(), c.name() + ".nt_transposed", d.k, d.n);
  if (d.k > 0) transpose(stream, b, bt);
  GemmOptions nn = options;
  nn.nt_path = GemmPath::Direct;
  gemm(stream, Transpose::NN, a, bt, c, e, nn);
}

}  // namespace

const char* transposeName(Transpose t) {
  switch (t) {
    case Transpose::NN: return "NN";
    case Transpose::NT: return "NT";
    default: return "TN";
  }
}

GemmTiles gemmTiles(const rt::Context& context, Transpose t) {
  const uint32_t sg = context.limits().subgroup_size;
  // Measured with `lightloc-bench gemm --sweep` on lavapipe (2 cores). At 16 lanes (512 bits) NN
  // and NT gain up to 32 rows (head shape 65536x1074x537: NN 76 -> 91, NT 60 -> 78 GFLOP/s at 16
  // -> 32 rows; 48 and 64 rows fall to 8), TN does not (32 rows: 61 against 67). At 8 lanes 16
  // rows is the fastest shape (NN 59 vs 53 GFLOP/s at 12 rows; 24 rows spill). The TN loop-count
  // cap in gemm() keeps 16 rows correct for any K. GPUs with wide subgroups use 8 rows, which
  // keeps more workgroups in flight.
  if (sg == 16 && context.isLavapipe() && t != Transpose::TN) return {sg, 32};
  if (sg <= 16) return {sg, 16};
  return {sg, 8};
}

uint64_t gemmTnChunk(const rt::Context&) {
  // Chunks help the direct kernel on lavapipe at long reductions (537x1074x65536: 43 -> 67 GFLOP/s
  // at 2048 rows; none at 16384x512x512), but lavapipe takes the transposed path there
  // (useTransposedTn) except with a fused ReLU, which a chunked reduction cannot apply. So no
  // device chunks by default; the option stays for tuning.
  return 0;
}

void gemm(rt::Stream& stream, Transpose t, const Tensor& a, const Tensor& b, Tensor& c, const GemmEpilogue& e,
          const GemmOptions& options) {
  const Dims d = checkShapes(t, a, b, c, e);
  rt::Context& ctx = c.context();
  GemmTiles tiles = options.tiles.subgroup ? options.tiles : gemmTiles(ctx, t);
  if (tiles.subgroup != ctx.limits().subgroup_size) {
    throw Error("gemm: tiles for subgroup size " + std::to_string(tiles.subgroup) + " on a device with subgroup size " +
                std::to_string(ctx.limits().subgroup_size));
  }
  if (t == Transpose::TN && (tiles.rows % 4 != 0 || tiles.subgroup % (tiles.rows / 4) != 0)) {
    throw Error("gemm TN: rows per workgroup must be a multiple of 4 dividing 4 x subgroup size");
  }
  if (d.n == 0 && e.a_sums && d.m > 0) throw Error("gemm: a_sums '" + e.a_sums->name() + "' needs N > 0");
  if (d.m == 0 || d.n == 0) return;
  if (rt::resolveKernelFamily(ctx, options.kernel) == rt::KernelFamily::Tiled) {
    gemmTiled(stream, t, a, b, c, e, options);
    return;
  }

  const GemmBindingLimits limits = gemmBindingLimits(ctx, options.max_binding_bytes);
  const uint64_t limit_storage = limits.storage;
  if (t == Transpose::TN && useTransposedTn(ctx, options, e, d, limit_storage)) {
    gemmTnByTranspose(stream, a, b, c, e, options, d, limit_storage);
    return;
  }
  if (t == Transpose::NT && useTransposedNt(ctx, options, d, b, limits)) {
    gemmNtByTranspose(stream, a, b, c, e, options, d);
    return;
  }
  checkGemmASums(e, limits);

  using K = rt::BindingKind;
  // Specialised per epilogue (shaders/gemm.comp): mask, a_sums.
  const rt::Pipeline& pipeline =
      ctx.pipelines().get({shaderName(t),
                           {K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage, K::TexelVec4, K::Storage},
                           sizeof(GemmParams),
                           {tiles.subgroup, tiles.rows, e.mask ? 1u : 0u, e.a_sums ? 1u : 0u}});
  // Unused bindings get one row of C: valid for either binding kind and never read.
  const rt::BufferView unused = c.rowView(0, 1);
  const rt::BufferView bias = e.bias ? e.bias->view() : unused;
  const rt::BufferView a_sums = e.a_sums ? e.a_sums->view() : unused;
  const uint64_t mask_stride = e.mask ? e.mask->stride() : 0;
  auto maskRows = [&](uint64_t first, uint64_t count) { return e.mask ? e.mask->rowView(first, count) : unused; };
  const uint32_t base_flags =
      (e.bias ? kGemmFlagBias : 0) | (e.relu ? kGemmFlagRelu : 0) | (e.accumulate ? kGemmFlagAccumulate : 0);
  const uint64_t groups_x = std::max<uint64_t>(((d.n + 3) / 4 + tiles.subgroup - 1) / tiles.subgroup, 1);
  const std::string label = std::string("gemm_") + transposeName(t) + " " + std::to_string(d.m) + "x" +
                            std::to_string(d.n) + "x" + std::to_string(d.k);
  auto params = [&](uint64_t rows, uint64_t k, uint32_t flags, uint64_t row0) {
    return GemmParams{static_cast<uint32_t>(rows),
                      static_cast<uint32_t>(d.n),
                      static_cast<uint32_t>(k),
                      static_cast<uint32_t>(a.stride()),
                      static_cast<uint32_t>(b.stride()),
                      static_cast<uint32_t>(c.stride()),
                      flags,
                      static_cast<uint32_t>(mask_stride),
                      static_cast<uint32_t>(row0)};
  };

  if (t != Transpose::TN) {
    // Rows of A and C are independent: an output (or an A, or a mask) beyond one binding splits M
    // into several dispatches. B is bound whole.
    if ((d.k + 3) / 4 > kGemmMaxLoopIterations) {
      throw Error(std::string("gemm ") + transposeName(t) + ": K = " + std::to_string(d.k) +
                  " is longer than one dispatch can loop over (" + std::to_string(4 * kGemmMaxLoopIterations) + ")");
    }
    const uint64_t step = planGemmRows(a, b, c, e, limits, 1, tiles.rows).step;
    for (uint64_t r0 = 0; r0 < d.m; r0 += step) {
      const uint64_t rows = std::min(step, d.m - r0);
      const GemmParams pc = params(rows, d.k, base_flags, r0);
      stream.dispatch(pipeline, {a.rowView(r0, rows), b.view(), bias, c.rowView(r0, rows), maskRows(r0, rows), a_sums},
                      &pc, groups_x, (rows + tiles.rows - 1) / tiles.rows, label, gemmFlops(rows, d.n, d.k));
    }
    return;
  }

  // TN: the reduction runs over rows of A and B; chunk K and accumulate the chunks in order.
  const uint64_t texel_rows = checkGemmTnBindings(a, b, c, e, limits);
  // lavapipe stops any shader loop silently after 65,535 iterations (LP_MAX_TGSI_LOOP_ITERATIONS);
  // the TN kernel runs K / (rows of A per fetch round) iterations, so cap K per dispatch well below.
  const uint64_t rows_per_round = tiles.subgroup / (tiles.rows / 4);
  const uint64_t loop_cap = kGemmMaxLoopIterations * rows_per_round;
  uint64_t step = std::min(loop_cap, texel_rows);
  const uint64_t tuned_chunk = options.tn_k_chunk ? options.tn_k_chunk : gemmTnChunk(ctx);
  if (tuned_chunk) step = std::min(step, tuned_chunk);
  const uint64_t groups_y = (d.m + tiles.rows - 1) / tiles.rows;
  if (d.k > step && e.relu) {
    throw Error("gemm TN: a chunked reduction cannot fuse ReLU; apply it separately");
  }
  const rt::BufferView c_view = c.view();
  if (d.k == 0) {
    const GemmParams pc = params(d.m, 0, base_flags, 0);
    stream.dispatch(pipeline, {a.view(), b.view(), bias, c_view, maskRows(0, d.m), a_sums}, &pc, groups_x, groups_y,
                    label, 0.0);
    return;
  }
  for (uint64_t k0 = 0; k0 < d.k; k0 += step) {
    const uint64_t rows = std::min(step, d.k - k0);
    uint32_t flags = base_flags;
    if (k0 > 0) flags = kGemmFlagAccumulate;  // bias and the caller's accumulate apply once
    const GemmParams pc = params(d.m, rows, flags, 0);
    stream.dispatch(pipeline, {a.rowView(k0, rows), b.rowView(k0, rows), bias, c_view, maskRows(0, d.m), a_sums}, &pc,
                    groups_x, groups_y, label, gemmFlops(d.m, d.n, rows));
  }
}

void gemmReference(Transpose t, uint64_t m, uint64_t n, uint64_t k, const std::vector<float>& a,
                   const std::vector<float>& b, std::vector<float>& c, const std::vector<float>* bias, bool relu,
                   bool accumulate, const std::vector<float>* mask) {
  c.resize(m * n);
  for (uint64_t i = 0; i < m; ++i) {
    for (uint64_t j = 0; j < n; ++j) {
      double acc = 0.0;
      for (uint64_t p = 0; p < k; ++p) {
        const double av = t == Transpose::TN ? a[p * m + i] : a[i * k + p];
        const double bv = t == Transpose::NT ? b[j * k + p] : b[p * n + j];
        acc += av * bv;
      }
      if (mask && !((*mask)[i * n + j] > 0.0f)) acc = 0.0;
      if (accumulate) acc += c[i * n + j];
      if (bias) acc += (*bias)[j];
      if (relu && acc < 0.0) acc = 0.0;
      c[i * n + j] = static_cast<float>(acc);
    }
  }
}

std::vector<float> gemmASumsReference(Transpose t, uint64_t m, uint64_t k, const std::vector<float>& a) {
  std::vector<float> sums(m);
  for (uint64_t i = 0; i < m; ++i) {
    double acc = 0.0;
    for (uint64_t p = 0; p < k; ++p) acc += t == Transpose::TN ? a[p * m + i] : a[i * k + p];
    sums[i] = static_cast<float>(acc);
  }
  return sums;
}

}  // namespace lightloc::ops
