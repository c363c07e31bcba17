// Launchers for shaders/segment_pool.comp and shaders/segment_pool_backward.comp. The row tensor
// (N x C, e.g. all stride-8 voxels of 100 frames x 512 channels) can exceed one binding, so both
// directions walk it in row chunks; the per-segment tensors (S x C) are bound whole.
#include "ops/segment_pool.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <limits>
#include <numeric>

namespace lightloc::ops {

namespace {

// Mirrors `SegmentPoolParams` in shaders/segment_pool.comp.
struct SegmentPoolParams {
  uint32_t segments, rows, stride4, cols, row0, chunk_rows, flags;
};
static_assert(sizeof(SegmentPoolParams) == 28, "must match shaders/segment_pool.comp");

// Mirrors `SegmentPoolBackwardParams` in shaders/segment_pool_backward.comp.
struct SegmentPoolBackwardParams {
  uint32_t segments, rows, stride4, cols, row0, chunk_rows;
};
static_assert(sizeof(SegmentPoolBackwardParams) == 24, "must match shaders/segment_pool_backward.comp");

constexpr uint32_t kAccumulate = 1, kFinish = 2;
// Rows one forward pass walks per output: lavapipe ends an invocation after 65,535 loop iterations
// in all (LP_MAX_TGSI_LOOP_ITERATIONS); the shader visits 16 rows per iteration, so longer inputs
// are split over row chunks of 2^19 rows (32,768 iterations).
constexpr uint64_t kMaxRowsPerPass = 1u << 19;

const char* modeName(SegmentReduce mode) {
  switch (mode) {
    case SegmentReduce::Sum: return "sum";
    case SegmentReduce::Mean: return "mean";
    default: return "max";
  }
}

// Rows per chunk of a row tensor so that its binding fits the device (or `max_binding_bytes`),
// rounded so every chunk starts at an offset the device accepts for texel buffers.
uint64_t chunkRows(const Tensor& t, uint64_t max_binding_bytes) {
  const rt::DeviceLimits& lim = t.context().limits();
  uint64_t limit = std::min<uint64_t>(lim.max_storage_buffer_range, lim.max_texel_buffer_elements * 16);
  if (max_binding_bytes) limit = std::min(limit, max_binding_bytes);
  const uint64_t row_bytes = std::max<uint64_t>(t.stride() * 4, 16);
  // Chunks start at row multiples whose byte offset satisfies both texel and storage alignment.
  const uint64_t align = std::lcm(std::max<uint64_t>(lim.min_texel_offset_alignment, 1),
                                  std::max<uint64_t>(lim.min_storage_offset_alignment, 1));
  const uint64_t align_rows = align / std::gcd(align, row_bytes);
  const uint64_t rows = std::max<uint64_t>(limit / row_bytes, 1);
  return std::max<uint64_t>(rows / align_rows * align_rows, align_rows);
}

// Checks the offsets tensor and returns the segment count.
uint64_t checkOffsets(const char* op, const Tensor& offsets) {
  requireDefined(op, offsets, "offsets");
  if (offsets.dtype() != DType::I32 || offsets.rows() != 1 || offsets.cols() == 0) {
    throw Error(std::string(op) + ": offsets " + describe(offsets) + " must be an I32 1 x (segments + 1) tensor");
  }
  return offsets.cols() - 1;
}

void checkPerSegment(const char* op, const Tensor& t, uint64_t segments, uint64_t cols, DType dtype, const char* role) {
  requireDefined(op, t, role);
  if (t.rows() != segments || t.cols() != cols || t.dtype() != dtype) {
    throw Error(std::string(op) + ": " + role + " " + describe(t) + " must be " + std::to_string(segments) + " x " +
                std::to_string(cols) + (dtype == DType::I32 ? " I32" : " F32"));
  }
}

void checkRowCount(const char* op, const Tensor& t) {
  if (t.rows() > std::numeric_limits<int32_t>::max()) {
    throw Error(std::string(op) + ": " + describe(t) + " has more rows than int32 offsets can address");
  }
}

}  // namespace

void checkSegmentOffsets(std::span<const int32_t> offsets, uint64_t rows, const std::string& what) {
  if (offsets.empty()) throw InputError(what + ": segment offsets are empty (need segments + 1 entries)");
  if (offsets.front() != 0) {
    throw InputError(what + ": segment offsets[0] is " + std::to_string(offsets.front()) + ", must be 0");
  }
  for (size_t i = 1; i < offsets.size(); ++i) {
    if (offsets[i] < offsets[i - 1]) {
      throw InputError(what + ": segment offsets[" + std::to_string(i) + "] = " + std::to_string(offsets[i]) +
                       " is less than offsets[" + std::to_string(i - 1) + "] = " + std::to_string(offsets[i - 1]));
    }
  }
  if (static_cast<uint64_t>(offsets.back()) != rows) {
    throw InputError(what + ": last segment offset is " + std::to_string(offsets.back()) + ", must equal the " +
                     std::to_string(rows) + " rows");
  }
}

void segmentPool(rt::Stream& stream, SegmentReduce mode, const Tensor& in, const Tensor& offsets, Tensor& out,
                 Tensor* argmax, uint64_t max_binding_bytes) {
  const char* op = "segmentPool";
  requireDefined(op, in, "input");
  checkRowCount(op, in);
  const uint64_t segments = checkOffsets(op, offsets);
  checkPerSegment(op, out, segments, in.cols(), DType::F32, "output");
  const bool is_max = mode == SegmentReduce::Max;
  if (is_max) {
    if (!argmax) throw Error("segmentPool max: an argmax tensor is required for the backward pass");
    checkPerSegment(op, *argmax, segments, in.cols(), DType::I32, "argmax");
  }
  if (segments == 0) return;
  rt::Context& ctx = in.context();
  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get({std::string("segment_pool_") + modeName(mode),
                                               {K::TexelVec4, K::TexelInt, K::Storage, K::Storage},
                                               sizeof(SegmentPoolParams),
                                               {kWorkgroup}});
  const uint64_t step = std::min(chunkRows(in, max_binding_bytes), kMaxRowsPerPass);
  const uint64_t stride4 = in.stride() / 4;
  const uint64_t groups = (segments * stride4 + kWorkgroup - 1) / kWorkgroup;
  const rt::BufferView argmax_view = is_max ? argmax->view() : out.view();
  // At least one pass even for 0 rows, so that every output (and argmax) is written.
  uint64_t r0 = 0;
  do {
    const uint64_t n = std::min(step, in.rows() - r0);
    SegmentPoolParams params{static_cast<uint32_t>(segments),
                             static_cast<uint32_t>(in.rows()),
                             static_cast<uint32_t>(stride4),
                             static_cast<uint32_t>(in.cols()),
                             static_cast<uint32_t>(r0),
                             static_cast<uint32_t>(n),
                             (r0 > 0 ? kAccumulate : 0u) | (r0 + n >= in.rows() ? kFinish : 0u)};
    stream.dispatchLinear(p, {in.rowView(r0, n), offsets.view(), out.view(), argmax_view}, &params, groups,
                          std::string("segment_pool_") + modeName(mode));
    r0 += n;
  } while (r0 < in.rows());
}

void segmentPoolBackward(rt::Stream& stream, SegmentReduce mode, const Tensor& grad_out, const Tensor& offsets,
                         const Tensor* argmax, Tensor& grad_in, uint64_t max_binding_bytes) {
  const char* op = "segmentPoolBackward";
  requireDefined(op, grad_in, "grad_in");
  checkRowCount(op, grad_in);
  const uint64_t segments = checkOffsets(op, offsets);
  checkPerSegment(op, grad_out, segments, grad_in.cols(), DType::F32, "grad_out");
  const bool is_max = mode == SegmentReduce::Max;
  if (is_max) {
    if (!argmax) throw Error("segmentPoolBackward max: the argmax tensor of the forward pass is required");
    checkPerSegment(op, *argmax, segments, grad_in.cols(), DType::I32, "argmax");
  }
  if (grad_in.rows() == 0) return;
  rt::Context& ctx = grad_in.context();
  using K = rt::BindingKind;
  const rt::Pipeline& p = ctx.pipelines().get({std::string("segment_pool_backward_") + modeName(mode),
                                               {K::TexelVec4, K::TexelInt, K::TexelUvec4, K::Storage},
                                               sizeof(SegmentPoolBackwardParams),
                                               {kWorkgroup}});
  const uint64_t step = chunkRows(grad_in, max_binding_bytes);
  const uint64_t stride4 = grad_in.stride() / 4;
  const rt::BufferView argmax_view = is_max ? argmax->view() : grad_out.view();
  for (uint64_t r0 = 0; r0 < grad_in.rows(); r0 += step) {
    const uint64_t n = std::min(step, grad_in.rows() - r0);
    SegmentPoolBackwardParams params{static_cast<uint32_t>(segments), static_cast<uint32_t>(grad_in.rows()),
                                     static_cast<uint32_t>(stride4),  static_cast<uint32_t>(grad_in.cols()),
                                     static_cast<uint32_t>(r0),       static_cast<uint32_t>(n)};
    stream.dispatchLinear(p, {grad_out.view(), offsets.view(), argmax_view, grad_in.rowView(r0, n)}, &params,
                          (n * stride4 + kWorkgroup - 1) / kWorkgroup,
                          std::string("segment_pool_backward_") + modeName(mode));
  }
}

SegmentPoolResult segmentPoolReference(SegmentReduce mode, const std::vector<float>& in, uint64_t cols,
                                       const std::vector<int32_t>& offsets) {
  const uint64_t segments = offsets.empty() ? 0 : offsets.size() - 1;
  SegmentPoolResult r;
  r.out.assign(segments * cols, 0.0f);
  if (mode == SegmentReduce::Max) r.argmax.assign(segments * cols, -1);
  for (uint64_t s = 0; s < segments; ++s) {
    const int32_t lo = offsets[s], hi = offsets[s + 1];
    for (uint64_t c = 0; c < cols; ++c) {
      if (mode == SegmentReduce::Max) {
        for (int32_t row = lo; row < hi; ++row) {
          const float v = in[row * cols + c];
          if (row == lo || v > r.out[s * cols + c]) {
            r.out[s * cols + c] = v;
            r.argmax[s * cols + c] = row;
          }
        }
        continue;
      }
      double acc = 0.0;
      for (int32_t row = lo; row < hi; ++row) acc += in[row * cols + c];
      if (mode == SegmentReduce::Mean && hi > lo) acc /= hi - lo;
      r.out[s * cols + c] = static_cast<float>(acc);
    }
  }
  return r;
}

std::vector<float> segmentPoolBackwardReference(SegmentReduce mode, const std::vector<float>& grad_out, uint64_t rows,
                                                uint64_t cols, const std::vector<int32_t>& offsets,
                                                const std::vector<int32_t>& argmax) {
  std::vector<float> grad_in(rows * cols, 0.0f);
  for (uint64_t s = 0; s + 1 < offsets.size(); ++s) {
    const int32_t lo = offsets[s], hi = offsets[s + 1];
    for (int32_t row = lo; row < hi; ++row) {
      for (uint64_t c = 0; c < cols; ++c) {
        const double g = grad_out[s * cols + c];
        if (mode == SegmentReduce::Sum) grad_in[row * cols + c] = static_cast<float>(g);
        if (mode == SegmentReduce::Mean) grad_in[row * cols + c] = static_cast<float>(g / (hi - lo));
        if (mode == SegmentReduce::Max && argmax[s * cols + c] == row) grad_in[row * cols + c] = static_cast<float>(g);
      }
    }
  }
  return grad_in;
}

}  // namespace lightloc::ops
