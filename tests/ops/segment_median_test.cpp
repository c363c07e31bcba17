// Per-segment lower median against std::nth_element: even and odd counts, ties, negatives,
// empty segments, one long segment, > 65,535 segments, determinism and shape errors.
#include "ops/segment_median.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <random>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class SegmentMedianTest : public GpuTest {};

std::vector<float> run(rt::Context& ctx, const std::vector<float>& v, const std::vector<int32_t>& off) {
  Tensor values = Tensor::fromHost(ctx, "values", 1, v.size(), v), offsets(ctx, "offsets", 1, off.size(), DType::I32);
  offsets.uploadInts(off);
  Tensor out(ctx, "median", 1, off.size() - 1);
  rt::Stream s(ctx);
  segmentMedian(s, values, offsets, out);
  s.submitAndWait();
  return out.download();
}

// Bitwise equality that also treats NaN == NaN (empty segments).
void expectSameFloats(const std::vector<float>& got, const std::vector<float>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (size_t i = 0; i < got.size(); ++i) {
    if (std::isnan(want[i])) {
      EXPECT_TRUE(std::isnan(got[i])) << "segment " << i;
    } else {
      EXPECT_EQ(got[i], want[i]) << "segment " << i;
    }
  }
}

TEST_F(SegmentMedianTest, LowerMiddleElementForEvenCounts) {
  auto& ctx = context();
  // Segments: {3, 1, 2} -> 2; {4, 1, 3, 2} -> 2 (lower middle); {} -> NaN; {-5} -> -5; {7, 7, -1, 7} -> 7.
  const std::vector<float> v = {3, 1, 2, 4, 1, 3, 2, -5, 7, 7, -1, 7};
  const std::vector<int32_t> off = {0, 3, 7, 7, 8, 12};
  const auto got = run(ctx, v, off);
  EXPECT_EQ(got[0], 2.0f);
  EXPECT_EQ(got[1], 2.0f);
  EXPECT_TRUE(std::isnan(got[2]));
  EXPECT_EQ(got[3], -5.0f);
  EXPECT_EQ(got[4], 7.0f);
}

TEST_F(SegmentMedianTest, RandomSegmentsMatchReference) {
  auto& ctx = context();
  std::mt19937 rng(3);
  std::vector<int32_t> off{0};
  for (int s = 0; s < 500; ++s) off.push_back(off.back() + static_cast<int32_t>(rng() % 300));
  auto v = test::randomFloats(off.back(), 4, -3.0f, 3.0f);
  for (size_t i = 0; i < v.size(); i += 7) v[i] = std::round(v[i]);  // plenty of ties
  expectSameFloats(run(ctx, v, off), segmentMedianReference(v, off));
}

TEST_F(SegmentMedianTest, OneLongSegmentAndSubnormals) {
  auto& ctx = context();
  // 300,001 values: far more loop iterations than lavapipe allows one lane (65,535) if a lane
  // walked the segment alone, as the first version did.
  auto v = test::randomFloats(300001, 5, 0.0f, 1e-3f);  // L1-loss-like: non-negative
  v[17] = 1e-40f;
  v[18] = -0.0f;
  const std::vector<int32_t> off = {0, 300001};
  expectSameFloats(run(ctx, v, off), segmentMedianReference(v, off));
}

TEST_F(SegmentMedianTest, MoreThan65535Segments) {
  auto& ctx = context();
  std::vector<int32_t> off{0};
  for (int s = 0; s < 70000; ++s) off.push_back(off.back() + (s % 5 == 0 ? 2 : s % 5 == 1));  // 0, 1 or 2 values
  const auto v = test::randomFloats(off.back(), 6);
  expectSameFloats(run(ctx, v, off), segmentMedianReference(v, off));
}

TEST_F(SegmentMedianTest, Deterministic) {
  auto& ctx = context();
  const std::vector<int32_t> off = {0, 256, 513, 1000};
  const auto v = test::randomFloats(1000, 7);
  const auto a = run(ctx, v, off), b = run(ctx, v, off);
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * 4));
}

TEST_F(SegmentMedianTest, BadShapesAreErrors) {
  auto& ctx = context();
  Tensor values(ctx, "voxel_loss", 1, 10), offsets(ctx, "frame_offsets", 1, 4, DType::I32);
  Tensor out(ctx, "frame_median", 1, 2), float_offsets(ctx, "frame_offsets", 1, 4), matrix(ctx, "voxel_loss", 10, 3);
  rt::Stream s(ctx);
  EXPECT_THROW(segmentMedian(s, values, offsets, out), Error);
  Tensor good_out(ctx, "frame_median", 1, 3);
  EXPECT_THROW(segmentMedian(s, values, float_offsets, good_out), Error);
  EXPECT_THROW(segmentMedian(s, matrix, offsets, good_out), Error);
  if (ctx.isLavapipe()) {
    Tensor too_many(ctx, "voxel_loss", 1, 2000000);
    EXPECT_THROW(segmentMedian(s, too_many, offsets, good_out), Error);
  }
}

}  // namespace
}  // namespace lightloc::ops
