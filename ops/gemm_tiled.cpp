// Launcher of the tiled GEMM: tile checks against the device's limits, row chunks of NN/NT (C
// over up to four storage bindings, as in ops/gemm.cpp), reduction chunks of TN where A and B
// exceed a texel binding, and split-K with a fixed-order reduce where the tiles alone would leave
// the device idle (the weight gradient: 1074 x 1074 outputs over K = 65,536).
#include "ops/gemm_tiled.h"

#include "base/error.h"
#include "ops/gemm_bindings.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <string>
#include <vector>

namespace lightloc::ops {

namespace {

// Mirrors `GemmTiledParams` in shaders/gemm_tiled.comp.
struct GemmTiledParams {
  uint32_t m, n, k;
  uint32_t lda, ldb, ldc;
  uint32_t flags;
  uint32_t rows_per_c;
  uint32_t ldmask;
  uint32_t row0;
  uint32_t k_split;
};
static_assert(sizeof(GemmTiledParams) == 44, "must match shaders/gemm_tiled.comp");

// Mirrors `GemmReduceParams` in shaders/gemm_tiled_reduce.comp.
struct GemmReduceParams {
  uint32_t m, n, ldc, ldp, ldmask, flags, slices;
};
static_assert(sizeof(GemmReduceParams) == 28, "must match shaders/gemm_tiled_reduce.comp");

// A slice shorter than this gains less from parallelism than its slab costs to write and reduce.
constexpr uint64_t kMinSliceK = 256;
// Scratch for the slices' partial sums (also bounded by the binding limits).
constexpr uint64_t kSlabBudgetBytes = 256ull << 20;
constexpr uint32_t kReduceWorkgroup = 64;
// Rows per alignment unit of a chunk: 16 rows of at least 16 bytes are 256 bytes, the largest
// offset alignment Vulkan allows (ops/tensor/tensor.h, kSubTensorAlignmentBytes).
constexpr uint64_t kRowAlignment = 16;

const char* tiledShaderName(Transpose t) {
  switch (t) {
    case Transpose::NN: return "gemm_tiled_nn";
    case Transpose::NT: return "gemm_tiled_nt";
    default: return "gemm_tiled_tn";
  }
}

uint64_t ceilDiv(uint64_t a, uint64_t b) { return (a + b - 1) / b; }

std::string describeTile(const rt::GemmTile& t) {
  return std::to_string(t.bm) + "x" + std::to_string(t.bn) + "x" + std::to_string(t.bk) + " (" + std::to_string(t.tm) +
         "x" + std::to_string(t.tn) + " per thread)";
}

void checkTile(const rt::Context& ctx, const rt::GemmTile& t, const Tensor& c) {
  const bool shape_ok = t.bm && t.bn && t.bk && t.tm && t.tn && t.bm % t.tm == 0 && t.bn % t.tn == 0 && t.tm % 4 == 0 &&
                        t.tn % 4 == 0 && t.bk % 4 == 0;
  if (!shape_ok) {
    throw Error("gemm (tiled): tile " + describeTile(t) +
                " must have BM, BN multiples of TM, TN, and TM, TN, BK multiples of 4");
  }
  const rt::DeviceLimits& l = ctx.limits();
  if (t.threads() > l.max_workgroup_invocations) {
    throw DeviceError("gemm (tiled) into '" + c.name() + "': tile " + describeTile(t) + " needs " +
                      std::to_string(t.threads()) + " threads; maxComputeWorkGroupInvocations is " +
                      std::to_string(l.max_workgroup_invocations));
  }
  if (t.sharedBytes() > l.max_shared_memory) {
    throw DeviceError("gemm (tiled) into '" + c.name() + "': tile " + describeTile(t) + " stages " +
                      std::to_string(t.sharedBytes()) + " bytes; maxComputeSharedMemorySize is " +
                      std::to_string(l.max_shared_memory));
  }
}

}  // namespace

rt::GemmTile gemmTiledTile(const rt::Context& context, const GemmOptions& options) {
  return options.tile.bm ? options.tile : rt::kernelProfile(context).gemm;
}

uint32_t gemmSplitK(const rt::KernelProfile& profile, const rt::GemmTile& tile, uint64_t m, uint64_t n, uint64_t k,
                    uint32_t requested) {
  if (k == 0 || tile.bk == 0) return 1;
  const uint64_t steps = ceilDiv(k, tile.bk);
  const uint64_t needed = ceilDiv(steps, kGemmMaxLoopIterations);
  uint64_t slices = requested;
  if (slices == 0) {
    const uint64_t groups = ceilDiv(m, tile.bm) * ceilDiv(n, tile.bn);
    slices = groups >= profile.split_target_groups ? 1 : ceilDiv(profile.split_target_groups, groups);
    slices = std::min<uint64_t>({slices, profile.max_splits, std::max<uint64_t>(k / kMinSliceK, 1)});
  }
  slices = std::clamp<uint64_t>(slices, needed, steps);
  // Equal slices of whole steps, none empty.
  const uint64_t per_slice = ceilDiv(steps, slices);
  return static_cast<uint32_t>(ceilDiv(steps, per_slice));
}

void gemmTiled(rt::Stream& stream, Transpose t, const Tensor& a, const Tensor& b, Tensor& c, const GemmEpilogue& e,
               const GemmOptions& options) {
  rt::Context& ctx = c.context();
  const uint64_t m = c.rows(), n = c.cols(), k = t == Transpose::TN ? a.rows() : a.cols();
  const rt::KernelProfile profile = rt::kernelProfile(ctx);
  const rt::GemmTile tile = options.tile.bm ? options.tile : profile.gemm;
  checkTile(ctx, tile, c);
  const GemmBindingLimits limits = gemmBindingLimits(ctx, options.max_binding_bytes);
  const uint64_t limit_storage = limits.storage, limit_texel = limits.texel;
  checkGemmASums(e, limits);
  const uint64_t tiles_n = ceilDiv(n, tile.bn);

  using K = rt::BindingKind;
  const std::vector<K> gemm_bindings{K::TexelVec4, K::TexelVec4, K::TexelVec4, K::Storage, K::Storage,
                                     K::Storage,   K::Storage,   K::TexelVec4, K::Storage};
  auto pipeline = [&](uint64_t parts, bool partial) -> const rt::Pipeline& {
    return ctx.pipelines().get(
        {tiledShaderName(t),
         gemm_bindings,
         sizeof(GemmTiledParams),
         {tile.threads(), tile.bm, tile.bn, tile.bk, tile.tm, tile.tn, static_cast<uint32_t>(parts),
          (e.mask && !partial) ? 1u : 0u, e.a_sums ? 1u : 0u, partial ? 1u : 0u}});
  };
  const rt::BufferView unused = c.rowView(0, 1);  // valid for any binding kind, never read
  const rt::BufferView bias = e.bias ? e.bias->view() : unused;
  const rt::BufferView a_sums = e.a_sums ? e.a_sums->view() : unused;
  const uint64_t mask_stride = e.mask ? e.mask->stride() : 0;
  auto maskRows = [&](uint64_t first, uint64_t count) { return e.mask ? e.mask->rowView(first, count) : unused; };
  const std::string label = std::string("gemm_tiled_") + transposeName(t) + " " + std::to_string(m) + "x" +
                            std::to_string(n) + "x" + std::to_string(k);
  const uint32_t base_flags =
      (e.bias ? kGemmFlagBias : 0) | (e.relu ? kGemmFlagRelu : 0) | (e.accumulate ? kGemmFlagAccumulate : 0);

  // One pass: rows x K of the product into `outputs` (C's rows r0.., over `parts` bindings).
  auto pass = [&](const rt::BufferView& av, const rt::BufferView& bv, uint64_t r0, uint64_t rows, uint64_t kk,
                  uint32_t flags, std::vector<rt::BufferView> outputs, uint64_t rows_per_c) {
    const uint64_t parts = outputs.size();
    const bool whole = parts == 1 && rows == m;  // split-K writes C through one binding
    uint64_t slices = whole ? gemmSplitK(profile, tile, rows, n, kk, options.split_k) : 1;
    const uint64_t steps = std::max<uint64_t>(ceilDiv(kk, tile.bk), 1);
    if (slices > 1) {
      const uint64_t slab_limit = std::min({limit_storage, limit_texel, kSlabBudgetBytes});
      const uint64_t slab_bytes = rows * ((n + 3) / 4 * 4) * 4;
      slices = std::min<uint64_t>(slices, std::max<uint64_t>(slab_limit / std::max<uint64_t>(slab_bytes, 16), 1));
      slices = ceilDiv(steps, ceilDiv(steps, slices));
    }
    const uint64_t k_split = ceilDiv(steps, slices) * tile.bk;
    if (ceilDiv(k_split, tile.bk) > kGemmMaxLoopIterations) {
      throw Error(label + ": K = " + std::to_string(kk) + " is longer than one dispatch can loop over here (" +
                  std::to_string(kGemmMaxLoopIterations * tile.bk) + " per slice; C '" + c.name() +
                  "' is too large to split the reduction)");
    }
    const uint64_t groups_x = tiles_n * slices;
    if (groups_x > ctx.limits().max_workgroup_count[0]) {
      throw DeviceError(label + ": " + std::to_string(groups_x) + " workgroups along x exceed the device's limit");
    }
    const uint64_t groups_y = ceilDiv(rows, tile.bm);
    const double flops = gemmFlops(rows, n, kk);
    auto params = [&](uint64_t ldc, uint32_t f) {
      return GemmTiledParams{static_cast<uint32_t>(rows),
                             static_cast<uint32_t>(n),
                             static_cast<uint32_t>(kk),
                             static_cast<uint32_t>(a.stride()),
                             static_cast<uint32_t>(b.stride()),
                             static_cast<uint32_t>(ldc),
                             f,
                             static_cast<uint32_t>(rows_per_c),
                             static_cast<uint32_t>(mask_stride),
                             static_cast<uint32_t>(r0),
                             static_cast<uint32_t>(k_split)};
    };
    if (slices == 1) {
      while (outputs.size() < kGemmOutputBindings) outputs.push_back(outputs.front());  // never indexed
      const GemmTiledParams pc = params(c.stride(), flags);
      stream.dispatch(pipeline(parts, false),
                      {av, bv, bias, outputs[0], outputs[1], outputs[2], outputs[3], maskRows(r0, rows), a_sums}, &pc,
                      groups_x, groups_y, label, flops);
      return;
    }
    Tensor partials(ctx, c.name() + ".split_k", slices * rows, n);
    Tensor sum_partials = e.a_sums ? Tensor(ctx, c.name() + ".split_k_sums", 1, slices * rows) : Tensor();
    const rt::BufferView sums_view = e.a_sums ? sum_partials.view() : unused;
    const GemmTiledParams pc = params(partials.stride(), 0);
    const rt::BufferView pv = partials.view();
    stream.dispatch(pipeline(1, true), {av, bv, bias, pv, pv, pv, pv, unused, sums_view}, &pc, groups_x, groups_y,
                    label, flops);
    const rt::Pipeline& reduce =
        ctx.pipelines().get({"gemm_tiled_reduce",
                             {K::TexelVec4, K::TexelVec4, K::Storage, K::TexelVec4, K::TexelFloat, K::Storage},
                             sizeof(GemmReduceParams),
                             {kReduceWorkgroup, e.mask ? 1u : 0u, e.a_sums ? 1u : 0u}});
    const GemmReduceParams rp{static_cast<uint32_t>(rows),        static_cast<uint32_t>(n),
                              static_cast<uint32_t>(c.stride()),  static_cast<uint32_t>(partials.stride()),
                              static_cast<uint32_t>(mask_stride), flags,
                              static_cast<uint32_t>(slices)};
    const uint64_t threads = std::max<uint64_t>(rows * ((n + 3) / 4), rows);
    stream.dispatchLinear(reduce, {pv, bias, c.view(), maskRows(0, rows), sums_view, a_sums}, &rp,
                          ceilDiv(threads, kReduceWorkgroup), "gemm_tiled_reduce");
  };

  if (t != Transpose::TN) {
    // As ops/gemm.cpp: rows of A and C are independent; C spans up to four bindings, and only
    // operands beyond that (or beyond a texel binding) split M. B is bound whole.
    // Chunks start at multiples of kRowAlignment rows, so that every row view is 256-byte aligned;
    // a tile may span two bindings of C (the kernel picks the binding per row).
    const GemmRowPlan plan = planGemmRows(a, b, c, e, limits, kGemmOutputBindings, kRowAlignment);
    const uint64_t rows_per_c = plan.rows_per_c, step = plan.step;
    for (uint64_t r0 = 0; r0 < m; r0 += step) {
      const uint64_t rows = std::min(step, m - r0);
      std::vector<rt::BufferView> outputs;
      for (uint64_t first = 0; first < rows; first += rows_per_c) {
        outputs.push_back(c.rowView(r0 + first, std::min(rows_per_c, rows - first)));
      }
      pass(a.rowView(r0, rows), b.view(), r0, rows, k, base_flags, std::move(outputs), rows_per_c);
    }
    return;
  }

  // TN: the reduction runs over rows of A and B; chunks beyond a texel binding accumulate in order.
  const uint64_t step = checkGemmTnBindings(a, b, c, e, limits);
  if (k > step && e.relu) throw Error("gemm TN: a chunked reduction cannot fuse ReLU; apply it separately");
  if (k == 0) {
    pass(a.view(), b.view(), 0, m, 0, base_flags, {c.view()}, m);
    return;
  }
  for (uint64_t k0 = 0; k0 < k; k0 += step) {
    const uint64_t rows = std::min(step, k - k0);
    // Bias and the caller's accumulate apply once; the mask multiplies every chunk alike.
    pass(a.rowView(k0, rows), b.rowView(k0, rows), 0, m, rows, k0 > 0 ? kGemmFlagAccumulate : base_flags, {c.view()},
         m);
  }
}

}  // namespace lightloc::ops
