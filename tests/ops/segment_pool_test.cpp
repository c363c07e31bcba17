// Per-segment pooling against the double-precision reference (empty segments, one long segment,
// row chunking, > 65,535 workgroups), backward against finite differences, determinism, errors.
#include "ops/segment_pool.h"

#include "base/error.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class SegmentPoolTest : public GpuTest {};

constexpr SegmentReduce kModes[] = {SegmentReduce::Sum, SegmentReduce::Mean, SegmentReduce::Max};

// Offsets of segments with the given row counts.
std::vector<int32_t> offsetsOf(const std::vector<int32_t>& counts) {
  std::vector<int32_t> off{0};
  for (int32_t c : counts) off.push_back(off.back() + c);
  return off;
}

Tensor intTensor(rt::Context& ctx, const char* name, const std::vector<int32_t>& v) {
  Tensor t(ctx, name, 1, v.size(), DType::I32);
  t.uploadInts(v);
  return t;
}

struct Pooled {
  std::vector<float> out;
  std::vector<int32_t> argmax;
};

Pooled runPool(rt::Context& ctx, SegmentReduce mode, const std::vector<float>& x, uint64_t rows, uint64_t cols,
               const std::vector<int32_t>& off, uint64_t max_binding_bytes = 0) {
  const uint64_t segments = off.size() - 1;
  Tensor in = Tensor::fromHost(ctx, "in", rows, cols, x), offsets = intTensor(ctx, "offsets", off);
  Tensor out(ctx, "out", segments, cols), argmax(ctx, "argmax", segments, cols, DType::I32);
  rt::Stream s(ctx);
  segmentPool(s, mode, in, offsets, out, &argmax, max_binding_bytes);
  s.submitAndWait();
  return {out.download(), mode == SegmentReduce::Max ? argmax.downloadInts() : std::vector<int32_t>{}};
}

std::vector<float> runBackward(rt::Context& ctx, SegmentReduce mode, const std::vector<float>& dy, uint64_t rows,
                               uint64_t cols, const std::vector<int32_t>& off, const std::vector<int32_t>& argmax,
                               uint64_t max_binding_bytes = 0) {
  const uint64_t segments = off.size() - 1;
  Tensor grad_out = Tensor::fromHost(ctx, "grad_out", segments, cols, dy), offsets = intTensor(ctx, "offsets", off);
  Tensor am(ctx, "argmax", segments, cols, DType::I32), grad_in(ctx, "grad_in", rows, cols);
  if (mode == SegmentReduce::Max) am.uploadInts(argmax);
  rt::Stream s(ctx);
  segmentPoolBackward(s, mode, grad_out, offsets, &am, grad_in, max_binding_bytes);
  s.submitAndWait();
  return grad_in.download();
}

void checkCase(rt::Context& ctx, const std::vector<int32_t>& counts, uint64_t cols, uint64_t max_binding_bytes = 0) {
  const auto off = offsetsOf(counts);
  const uint64_t rows = off.back(), segments = counts.size();
  const auto x = test::randomFloats(rows * cols, rows * 7 + cols);
  const auto dy = test::randomFloats(segments * cols, segments + cols);
  for (SegmentReduce mode : kModes) {
    SCOPED_TRACE("mode " + std::to_string(int(mode)));
    const auto want = segmentPoolReference(mode, x, cols, off);
    const Pooled got = runPool(ctx, mode, x, rows, cols, off, max_binding_bytes);
    const double longest = *std::max_element(counts.begin(), counts.end());
    test::expectClose(got.out, want.out, 1e-5, 1e-6 + 1e-7 * longest, "forward");  // fp32 in-order row sums
    if (mode == SegmentReduce::Max) {
      EXPECT_EQ(got.argmax, want.argmax);
    }
    const auto want_dx = segmentPoolBackwardReference(mode, dy, rows, cols, off, want.argmax);
    test::expectClose(runBackward(ctx, mode, dy, rows, cols, off, want.argmax, max_binding_bytes), want_dx, 1e-6, 1e-7,
                      "backward");
  }
}

TEST_F(SegmentPoolTest, AwkwardShapesMatchReference) {
  auto& ctx = context();
  checkCase(ctx, {1}, 1);
  checkCase(ctx, {3, 0, 5, 0, 0, 7}, 5);  // empty segments, including consecutive ones
  checkCase(ctx, {0, 0}, 3);              // 0 rows
  checkCase(ctx, {0, 4, 1}, 9);           // leading empty segment, odd width
  checkCase(ctx, {100000}, 2);            // one segment longer than lavapipe's 65,535-iteration loop limit
  checkCase(ctx, {3, 600000, 2}, 1);      // longer than one forward pass (2^19 rows)
  std::vector<int32_t> many(300);
  std::mt19937 rng(5);
  for (auto& c : many) c = static_cast<int32_t>(rng() % 9);
  checkCase(ctx, many, 13);
}

TEST_F(SegmentPoolTest, EmptySegmentsGiveZeroAndArgmaxMinusOne) {
  auto& ctx = context();
  const auto off = offsetsOf({2, 0, 1});
  const std::vector<float> x = {1, -2, 3, 4, -5, -6};  // 3 rows x 2 cols
  const Pooled mean = runPool(ctx, SegmentReduce::Mean, x, 3, 2, off);
  EXPECT_EQ(mean.out, (std::vector<float>{2, 1, 0, 0, -5, -6}));
  const Pooled max = runPool(ctx, SegmentReduce::Max, x, 3, 2, off);
  EXPECT_EQ(max.out, (std::vector<float>{3, 4, 0, 0, -5, -6}));
  EXPECT_EQ(max.argmax, (std::vector<int32_t>{1, 1, -1, -1, 2, 2}));
}

TEST_F(SegmentPoolTest, MaxTiesGoToTheFirstRow) {
  auto& ctx = context();
  const auto off = offsetsOf({4});
  const std::vector<float> x = {0, 7, 7, 1, 7, 7, 0, 7};  // 4 rows x 2 cols
  const Pooled max = runPool(ctx, SegmentReduce::Max, x, 4, 2, off);
  EXPECT_EQ(max.argmax, (std::vector<int32_t>{1, 0}));
  const auto dx = runBackward(ctx, SegmentReduce::Max, {1, 2}, 4, 2, off, max.argmax);
  EXPECT_EQ(dx, (std::vector<float>{0, 2, 1, 0, 0, 0, 0, 0}));
}

TEST_F(SegmentPoolTest, RowChunksGiveTheSameResult) {
  auto& ctx = context();
  // 16 rows x 6 cols (stride 8 = 32 bytes) per 512-byte chunk: segments straddle chunk borders.
  checkCase(ctx, {5, 0, 40, 17, 1, 33}, 6, 512);
  const auto off = offsetsOf({50, 30});
  const auto x = test::randomFloats(80 * 6, 3);
  for (SegmentReduce mode : kModes) {
    const Pooled whole = runPool(ctx, mode, x, 80, 6, off), chunked = runPool(ctx, mode, x, 80, 6, off, 512);
    EXPECT_EQ(whole.argmax, chunked.argmax);
    test::expectClose(chunked.out, whole.out, 1e-6, 1e-6, "chunked vs whole");
  }
}

TEST_F(SegmentPoolTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  // Backward: one invocation per (row, vec4): > 65535 * 64 rows of one vec4.
  const uint64_t rows = 65535ull * 64 + 100;
  const auto off = offsetsOf({static_cast<int32_t>(rows / 2), 0, static_cast<int32_t>(rows - rows / 2)});
  const std::vector<float> dy = {1, 2, 3, 4, 5, 6};
  const auto dx = runBackward(ctx, SegmentReduce::Mean, dy, rows, 2, off, {});
  ASSERT_EQ(dx.size(), rows * 2);
  const float a = static_cast<float>(1.0 / double(rows / 2)), b = static_cast<float>(6.0 / double(rows - rows / 2));
  EXPECT_FLOAT_EQ(dx[0], a);
  EXPECT_FLOAT_EQ(dx[rows * 2 - 1], b);
  size_t wrong = 0;
  for (uint64_t r = 0; r < rows; ++r) wrong += dx[r * 2] != (r < rows / 2 ? a : float(5.0 / double(rows - rows / 2)));
  EXPECT_EQ(wrong, 0u);
  // Forward: > 65535 * 64 (segment, vec4) pairs, nearly all of them empty segments.
  std::vector<int32_t> counts(65535 * 64 + 9, 0);
  for (size_t i = 0; i < counts.size(); i += 4099) counts[i] = 1 + i % 3;
  counts.back() = 2;
  const auto off2 = offsetsOf(counts);
  const auto x = test::randomFloats(off2.back(), 11);
  const Pooled sum = runPool(ctx, SegmentReduce::Sum, x, off2.back(), 1, off2);
  test::expectClose(sum.out, segmentPoolReference(SegmentReduce::Sum, x, 1, off2).out, 1e-6, 1e-7, "sum");
}

TEST_F(SegmentPoolTest, BackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const auto off = offsetsOf({3, 0, 4, 1});
  const uint64_t rows = 8, cols = 3;
  const auto x = test::randomFloats(rows * cols, 21);
  const auto w = test::randomFloats(4 * cols, 22);  // loss = sum w * pooled
  for (SegmentReduce mode : kModes) {
    SCOPED_TRACE("mode " + std::to_string(int(mode)));
    auto loss = [&](const std::vector<float>& xp) {
      return test::weightedSum(runPool(ctx, mode, xp, rows, cols, off).out, w);
    };
    const Pooled fwd = runPool(ctx, mode, x, rows, cols, off);
    const auto analytic = runBackward(ctx, mode, w, rows, cols, off, fwd.argmax);
    // Random inputs in [-1, 1) differ by far more than eps, so max never switches rows.
    const auto numeric = test::numericGradient(loss, x, 1e-3);
    size_t worst = 0;
    EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 1e-2, 1e-3, &worst))
        << "element " << worst << ": " << analytic[worst] << " vs " << numeric[worst];
  }
}

TEST_F(SegmentPoolTest, Deterministic) {
  auto& ctx = context();
  const auto off = offsetsOf({5000, 3, 7000});
  const auto x = test::randomFloats(12003 * 17, 8);
  const Pooled a = runPool(ctx, SegmentReduce::Mean, x, 12003, 17, off);
  const Pooled b = runPool(ctx, SegmentReduce::Mean, x, 12003, 17, off);
  EXPECT_EQ(0, std::memcmp(a.out.data(), b.out.data(), a.out.size() * 4));
}

TEST_F(SegmentPoolTest, BadShapesAndOffsetsAreErrors) {
  auto& ctx = context();
  Tensor in(ctx, "voxel_features", 10, 4), out(ctx, "frame_features", 2, 4), wrong(ctx, "frame_features", 3, 4);
  Tensor offsets = intTensor(ctx, "frame_offsets", {0, 4, 10});
  Tensor float_offsets(ctx, "frame_offsets", 1, 3);
  rt::Stream s(ctx);
  EXPECT_THROW(segmentPool(s, SegmentReduce::Mean, in, offsets, wrong), Error);
  EXPECT_THROW(segmentPool(s, SegmentReduce::Mean, in, float_offsets, out), Error);
  EXPECT_THROW(segmentPool(s, SegmentReduce::Max, in, offsets, out, nullptr), Error);
  EXPECT_THROW(checkSegmentOffsets(std::vector<int32_t>{0, 5, 3}, 3, "frames.bin"), InputError);
  EXPECT_THROW(checkSegmentOffsets(std::vector<int32_t>{1, 3}, 3, "frames.bin"), InputError);
  EXPECT_THROW(checkSegmentOffsets(std::vector<int32_t>{0, 2}, 3, "frames.bin"), InputError);
  EXPECT_THROW(checkSegmentOffsets(std::vector<int32_t>{}, 0, "frames.bin"), InputError);
  EXPECT_NO_THROW(checkSegmentOffsets(std::vector<int32_t>{0, 0, 3, 3}, 3, "frames.bin"));
}

}  // namespace
}  // namespace lightloc::ops
