// GEMM launcher: shape checks, per-device tiles, chunking over rows (NN, NT) or over the reduction
// dimension (TN) so that every binding fits the device's limits.
#include "ops/gemm.h"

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
};
static_assert(sizeof(GemmParams) == 28, "must match shaders/gemm.comp");

constexpr uint32_t kFlagBias = 1, kFlagRelu = 2, kFlagAccumulate = 4;
// Iterations of the kernel's main loop per dispatch: lavapipe ends loops after 65,535.
constexpr uint64_t kMaxLoopIterations = 32768;

const char* shaderName(Transpose t) {
  switch (t) {
    case Transpose::NN: return "gemm_nn";
    case Transpose::NT: return "gemm_nt";
    default: return "gemm_tn";
  }
}

const char* transposeName(Transpose t) {
  switch (t) {
    case Transpose::NN: return "NN";
    case Transpose::NT: return "NT";
    default: return "TN";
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
    case Transpose::NN: d = {a.rows(), b.cols(), a.cols()}; kb = b.rows(); break;
    case Transpose::NT: d = {a.rows(), b.rows(), a.cols()}; kb = b.cols(); break;
    case Transpose::TN: d = {a.cols(), b.cols(), a.rows()}; kb = b.rows(); break;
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
  if (d.m > UINT32_MAX || d.n > UINT32_MAX || d.k > UINT32_MAX) throw Error(what + "dimension exceeds 2^32");
  return d;
}

// Bytes of scratch per chunk of the transposed TN path: at most the allocator's shared-block
// size, so the scratch is carved from warm, reused memory (fresh pages cost ~10 us each here).
constexpr uint64_t kTnScratchBytes = 32ull << 20;

// On CPU devices the NN kernel is ~2.5x faster than the TN kernel (tools/bench --sweep), and a
// transpose costs one memory pass: C = A^T B runs as transpose(A chunk) then NN, chunk by chunk.
bool useTransposedTn(const rt::Context& ctx, const GemmOptions& o) {
  return o.tn_path == TnPath::Transpose || (o.tn_path == TnPath::Auto && ctx.isLavapipe());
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
  // Rows of the reduction per chunk: the M x kc scratch must fit the scratch budget and a
  // binding, and the NN kernel loops kc / 4 times.
  const uint64_t budget = std::min(kTnScratchBytes, limit_storage);
  uint64_t kc = std::max<uint64_t>(budget / (4 * std::max<uint64_t>(d.m, 1)) / 4 * 4, 4);
  kc = std::min({kc, 4 * kMaxLoopIterations, paddedStride(d.k)});
  if (d.k > kc && e.relu) throw Error("gemm TN: a chunked reduction cannot fuse ReLU; apply it separately");
  Tensor scratch(ctx, c.name() + ".tn_transposed", d.m, std::min(kc, d.k));
  stream.keepAlive(std::make_shared<Tensor>(scratch));
  GemmOptions nn = options;
  nn.tiles = {0, 0};
  for (uint64_t k0 = 0; k0 < d.k; k0 += kc) {
    const uint64_t rows = std::min(kc, d.k - k0);
    Tensor at = rows == scratch.cols() ? scratch : Tensor(ctx, c.name() + ".tn_transposed_tail", d.m, rows);
    if (rows != scratch.cols()) stream.keepAlive(std::make_shared<Tensor>(at));
    transpose(stream, a.rowSlice(k0, rows), at);
    GemmEpilogue chunk = e;
    if (k0 > 0) chunk = {nullptr, false, true};  // bias and the caller's accumulate apply once
    gemm(stream, Transpose::NN, at, b.rowSlice(k0, rows), c, chunk, nn);
  }
}

}  // namespace

GemmTiles gemmTiles(const rt::Context& context, Transpose) {
  const uint32_t sg = context.limits().subgroup_size;
  // Measured with `lightloc-bench gemm --sweep` on lavapipe (2 cores, subgroup 8): 16 rows per
  // subgroup is the fastest NN/NT/TN shape (NN 59 vs 53 GFLOP/s at 12 rows; 24 rows spill); the
  // TN loop-count cap in gemm() keeps 16 rows correct for any K. GPUs with wide subgroups use 8
  // rows, which keeps more workgroups in flight.
  if (sg <= 16) return {sg, 16};
  return {sg, 8};
}

uint64_t gemmTnChunk(const rt::Context&) {
  // Chunking the reduction into cache-sized pieces measured no faster on lavapipe (--sweep), so
  // no device chunks it by default; the option stays for tuning.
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
  if (d.m == 0 || d.n == 0) return;

  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get({shaderName(t), {K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage},
                                               sizeof(GemmParams), {tiles.subgroup, tiles.rows}});
  uint64_t limit_storage = ctx.limits().max_storage_buffer_range;
  uint64_t limit_texel = ctx.limits().max_texel_buffer_elements * 16;
  if (options.max_binding_bytes) {
    limit_storage = std::min(limit_storage, options.max_binding_bytes);
    limit_texel = std::min(limit_texel, options.max_binding_bytes);
  }
  const Tensor& bias = e.bias ? *e.bias : c;  // any valid binding when unused
  uint32_t base_flags = (e.bias ? kFlagBias : 0) | (e.relu ? kFlagRelu : 0) | (e.accumulate ? kFlagAccumulate : 0);
  const uint64_t groups_x = ((d.n + 3) / 4 + tiles.subgroup - 1) / tiles.subgroup;
  const std::string label = std::string("gemm_") + transposeName(t) + " " + std::to_string(d.m) + "x" +
                            std::to_string(d.n) + "x" + std::to_string(d.k);

  if (t != Transpose::TN) {
    // Rows of A and C are independent: chunk M. B is bound whole. The kernel loops K/4 times.
    if ((d.k + 3) / 4 > kMaxLoopIterations) {
      throw Error(std::string("gemm ") + transposeName(t) + ": K = " + std::to_string(d.k) +
                  " is longer than one dispatch can loop over (" + std::to_string(4 * kMaxLoopIterations) + ")");
    }
    if (b.bytes() > limit_texel) {
      throw DeviceError("gemm: operand B '" + b.name() + "' exceeds the device's texel-binding limit");
    }
    const uint64_t row_bytes = std::max(a.stride(), c.stride()) * 4;
    uint64_t step = std::max<uint64_t>(std::min(limit_storage, limit_texel) / std::max<uint64_t>(row_bytes, 16), 1);
    if (step >= tiles.rows) step = step / tiles.rows * tiles.rows;
    for (uint64_t r0 = 0; r0 < d.m; r0 += step) {
      const uint64_t rows = std::min(step, d.m - r0);
      GemmParams params{static_cast<uint32_t>(rows), static_cast<uint32_t>(d.n), static_cast<uint32_t>(d.k),
                        static_cast<uint32_t>(a.stride()), static_cast<uint32_t>(b.stride()),
                        static_cast<uint32_t>(c.stride()), base_flags};
      stream.dispatch(p, {a.rowView(r0, rows), b.view(), bias.view(), c.rowView(r0, rows)}, &params, groups_x,
                      (rows + tiles.rows - 1) / tiles.rows, label, gemmFlops(rows, d.n, d.k));
    }
    return;
  }

  if (useTransposedTn(ctx, options)) {
    gemmTnByTranspose(stream, a, b, c, e, options, d, limit_storage);
    return;
  }

  // TN: the reduction runs over rows of A and B; chunk K and accumulate the chunks in order.
  if (c.bytes() > limit_storage) {
    throw DeviceError("gemm TN: output C '" + c.name() + "' exceeds the device's storage-binding limit");
  }
  const uint64_t row_bytes = std::max(a.stride(), b.stride()) * 4;
  // lavapipe stops any shader loop silently after 65,535 iterations (LP_MAX_TGSI_LOOP_ITERATIONS);
  // the TN kernel runs K / (rows of A per fetch round) iterations, so cap K per dispatch well below.
  const uint64_t rows_per_round = tiles.subgroup / (tiles.rows / 4);
  const uint64_t loop_cap = kMaxLoopIterations * rows_per_round;
  uint64_t step = std::min(loop_cap, std::max<uint64_t>(limit_texel / std::max<uint64_t>(row_bytes, 16), 1));
  const uint64_t tuned_chunk = options.tn_k_chunk ? options.tn_k_chunk : gemmTnChunk(ctx);
  if (tuned_chunk) step = std::min(step, tuned_chunk);
  const uint64_t groups_y = (d.m + tiles.rows - 1) / tiles.rows;
  if (d.k > step && e.relu) {
    throw Error("gemm TN: a chunked reduction cannot fuse ReLU; apply it separately");
  }
  if (d.k == 0) {
    GemmParams params{static_cast<uint32_t>(d.m), static_cast<uint32_t>(d.n), 0, static_cast<uint32_t>(a.stride()),
                      static_cast<uint32_t>(b.stride()), static_cast<uint32_t>(c.stride()), base_flags};
    stream.dispatch(p, {a.view(), b.view(), bias.view(), c.view()}, &params, groups_x, groups_y, label, 0.0);
    return;
  }
  for (uint64_t k0 = 0; k0 < d.k; k0 += step) {
    const uint64_t rows = std::min(step, d.k - k0);
    uint32_t flags = base_flags;
    if (k0 > 0) flags = kFlagAccumulate;  // bias and the caller's accumulate apply once, in the first chunk
    GemmParams params{static_cast<uint32_t>(d.m), static_cast<uint32_t>(d.n), static_cast<uint32_t>(rows),
                      static_cast<uint32_t>(a.stride()), static_cast<uint32_t>(b.stride()),
                      static_cast<uint32_t>(c.stride()), flags};
    stream.dispatch(p, {a.rowView(k0, rows), b.rowView(k0, rows), bias.view(), c.view()}, &params, groups_x, groups_y,
                    label, gemmFlops(d.m, d.n, rows));
  }
}

void gemmReference(Transpose t, uint64_t m, uint64_t n, uint64_t k, const std::vector<float>& a,
                   const std::vector<float>& b, std::vector<float>& c, const std::vector<float>* bias, bool relu,
                   bool accumulate) {
  c.resize(m * n);
  for (uint64_t i = 0; i < m; ++i) {
    for (uint64_t j = 0; j < n; ++j) {
      double acc = 0.0;
      for (uint64_t p = 0; p < k; ++p) {
        const double av = t == Transpose::TN ? a[p * m + i] : a[i * k + p];
        const double bv = t == Transpose::NT ? b[j * k + p] : b[p * n + j];
        acc += av * bv;
      }
      if (accumulate) acc += c[i * n + j];
      if (bias) acc += (*bias)[j];
      if (relu && acc < 0.0) acc = 0.0;
      c[i * n + j] = static_cast<float>(acc);
    }
  }
}

}  // namespace lightloc::ops
