// Three-pass scan: block sums, a single-invocation scan of the block sums, per-block scans.
#include "ops/sparse/prefix_sum.h"

#include "base/error.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <memory>

namespace lightloc::ops::sparse {

namespace {

// Mirrors `ScanParams` in shaders/sparse_scan.comp.
struct ScanParams {
  uint32_t count, blocks;
};
static_assert(sizeof(ScanParams) == 8, "must match shaders/sparse_scan.comp");

constexpr uint32_t kBlock = 64;
// Block sums one invocation scans (sparse_scan.comp, PASS 2), well inside lavapipe's loop limit.
constexpr uint64_t kMaxSerialBlocks = 32768;

}  // namespace

void exclusivePrefixSum(rt::Stream& stream, const rt::BufferView& counts, uint64_t n, const rt::BufferView& out,
                        const rt::BufferView& total) {
  if (n > UINT32_MAX) throw Error("exclusivePrefixSum: " + std::to_string(n) + " counts exceed 2^32");
  rt::Context& ctx = stream.context();
  const uint64_t blocks = (n + kBlock - 1) / kBlock;
  auto block_sums = std::make_shared<rt::Buffer>(ctx, std::max<uint64_t>(blocks, 1) * 4, "prefix_sum.blocks");
  const rt::BufferView sums{block_sums, 0, block_sums->size()};
  using K = rt::BindingKind;
  const std::vector<K> kinds{K::Storage, K::Storage, K::Storage, K::Storage};
  auto& cache = ctx.pipelines();
  const rt::Pipeline& p1 = cache.get({"sparse_scan_blocks", kinds, sizeof(ScanParams), {kWorkgroup, kBlock}});
  const rt::Pipeline& p2 = cache.get({"sparse_scan_totals", kinds, sizeof(ScanParams), {kWorkgroup, kBlock}});
  const rt::Pipeline& p3 = cache.get({"sparse_scan_apply", kinds, sizeof(ScanParams), {kWorkgroup, kBlock}});
  ScanParams params{static_cast<uint32_t>(n), static_cast<uint32_t>(blocks)};
  const uint64_t groups = (blocks + kWorkgroup - 1) / kWorkgroup;
  stream.dispatchLinear(p1, {counts, sums, out, total}, &params, groups, "sparse_scan_blocks");
  if (blocks <= kMaxSerialBlocks) {
    stream.dispatchLinear(p2, {counts, sums, out, total}, &params, 1, "sparse_scan_totals");
    stream.dispatchLinear(p3, {counts, sums, out, total}, &params, groups, "sparse_scan_apply");
    return;
  }
  // Too many blocks for one invocation's loop (lavapipe stops a shader's loops after 65,535
  // iterations in all, silently): the block sums are scanned the same way, one level up.
  auto offsets_buffer = std::make_shared<rt::Buffer>(ctx, blocks * 4, "prefix_sum.block_offsets");
  const rt::BufferView offsets{offsets_buffer, 0, offsets_buffer->size()};
  exclusivePrefixSum(stream, sums, blocks, offsets, total);
  stream.dispatchLinear(p3, {counts, offsets, out, total}, &params, groups, "sparse_scan_apply");
}

}  // namespace lightloc::ops::sparse
