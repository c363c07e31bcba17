// Launcher for shaders/segment_median.comp: one workgroup (one subgroup) per segment.
#include "ops/segment_median.h"

#include "ops/shape_check.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <limits>

namespace lightloc::ops {

namespace {

// Mirrors `SegmentMedianParams` in shaders/segment_median.comp.
struct SegmentMedianParams {
  uint32_t segments, count;
};
static_assert(sizeof(SegmentMedianParams) == 8, "must match shaders/segment_median.comp");

// lavapipe ends an invocation after 65,535 loop iterations in all (LP_MAX_TGSI_LOOP_ITERATIONS).
constexpr uint64_t kLoopBudget = 50000;

// Loop iterations of one lane when `wg` lanes share a segment of up to `values` values: 32 passes,
// each over values / wg entries plus the combine over wg / sg subgroup counts.
uint64_t laneIterations(uint64_t values, uint32_t wg, uint32_t sg) {
  return 32 * ((values + wg - 1) / wg + wg / sg + 8);
}

// The narrowest workgroup (fewest barriers) whose lanes stay inside the loop budget for a segment
// as long as all `values` (the host does not know the segment lengths).
uint32_t medianWorkgroup(uint64_t values, uint32_t sg, uint32_t max_invocations) {
  uint32_t wg = sg;
  while (laneIterations(values, wg, sg) > kLoopBudget && wg * 2 <= std::min<uint32_t>(1024, max_invocations)) wg *= 2;
  return wg;
}

}  // namespace

void segmentMedian(rt::Stream& stream, const Tensor& values, const Tensor& offsets, Tensor& out) {
  requireDefined("segmentMedian", values, "values");
  requireDefined("segmentMedian", offsets, "offsets");
  requireDefined("segmentMedian", out, "output");
  if (values.rows() != 1 || values.dtype() != DType::F32) {
    throw Error("segmentMedian: values " + describe(values) + " must be an F32 1 x N vector");
  }
  if (values.cols() > static_cast<uint64_t>(std::numeric_limits<int32_t>::max())) {
    throw Error("segmentMedian: values " + describe(values) + " has more entries than int32 offsets can address");
  }
  if (offsets.rows() != 1 || offsets.cols() == 0 || offsets.dtype() != DType::I32) {
    throw Error("segmentMedian: offsets " + describe(offsets) + " must be an I32 1 x (segments + 1) vector");
  }
  const uint64_t segments = offsets.cols() - 1;
  if (out.rows() != 1 || out.cols() != segments || out.dtype() != DType::F32) {
    throw Error("segmentMedian: output " + describe(out) + " must be F32 1 x " + std::to_string(segments));
  }
  if (segments == 0) return;
  rt::Context& ctx = values.context();
  const uint32_t sg = ctx.limits().subgroup_size;
  // With a required subgroup size a workgroup holds at most maxComputeWorkgroupSubgroups subgroups.
  const uint32_t subgroups = ctx.description().features.max_compute_workgroup_subgroups;
  const uint32_t max_wg = subgroups ? std::min(ctx.limits().max_workgroup_invocations, subgroups * sg)
                                    : ctx.limits().max_workgroup_invocations;
  const uint32_t wg = medianWorkgroup(values.cols(), sg, max_wg);
  if (ctx.isLavapipe() && laneIterations(values.cols(), wg, sg) > kLoopBudget) {
    throw Error("segmentMedian: values " + describe(values) +
                " has too many entries for lavapipe's loop-iteration limit; split the segments over several calls");
  }
  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get(
      {"segment_median", {K::TexelFloat, K::TexelInt, K::Storage}, sizeof(SegmentMedianParams), {wg, sg}});
  SegmentMedianParams params{static_cast<uint32_t>(segments), static_cast<uint32_t>(values.cols())};
  stream.dispatchLinear(p, {values.view(), offsets.view(), out.view()}, &params, segments, "segment_median");
}

std::vector<float> segmentMedianReference(const std::vector<float>& values, const std::vector<int32_t>& offsets) {
  std::vector<float> out;
  for (size_t s = 0; s + 1 < offsets.size(); ++s) {
    std::vector<float> seg(values.begin() + offsets[s], values.begin() + offsets[s + 1]);
    if (seg.empty()) {
      out.push_back(std::numeric_limits<float>::quiet_NaN());
      continue;
    }
    const auto mid = seg.begin() + (seg.size() - 1) / 2;
    std::nth_element(seg.begin(), mid, seg.end());
    out.push_back(*mid);
  }
  return out;
}

}  // namespace lightloc::ops
