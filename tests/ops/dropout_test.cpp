// Philox-4x32-10 (known answers, device vs C++ twin) and inverted dropout: reference match, mask
// reproducibility per key, keep rate, backward mask, large grids, bad probabilities.
#include "ops/dropout.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/philox.h"
#include "ops/tensor/tensor.h"
#include "tests/support/gpu_test.h"

#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

// Random123's published known-answer vectors for philox4x32_10 (kat_vectors).
static_assert(philox4x32_10({0, 0, 0, 0}, {0, 0}) == PhiloxCounter{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8});

TEST(PhiloxTest, KnownAnswerVectors) {
  EXPECT_EQ(philox4x32_10({0, 0, 0, 0}, {0, 0}), (PhiloxCounter{0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8}));
  EXPECT_EQ(philox4x32_10({0xffffffff, 0xffffffff, 0xffffffff, 0xffffffff}, {0xffffffff, 0xffffffff}),
            (PhiloxCounter{0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd}));
  EXPECT_EQ(philox4x32_10({0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344}, {0xa4093822, 0x299f31d0}),
            (PhiloxCounter{0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1}));
}

class DropoutTest : public GpuTest {
 protected:
  // Dropout of `in` under {seed, step} and `stream_id`, downloaded.
  std::vector<float> runDropout(const std::vector<float>& in, uint64_t rows, uint64_t cols, uint32_t seed,
                                uint32_t step, uint32_t stream_id = 0, float p = 0.5f) {
    auto& ctx = context();
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, in), y(ctx, "y", rows, cols);
    Tensor key = makePhiloxKey(ctx, "key", seed, step);
    rt::Stream s(ctx);
    dropoutForward(s, x, y, {p, {&key, stream_id}});
    s.submitAndWait();
    return y.download();
  }
};

TEST_F(DropoutTest, DeviceWordsMatchCppTwinBitExactly) {
  auto& ctx = context();
  Tensor key = makePhiloxKey(ctx, "key", 2089 + 24601, 77);
  for (auto [rows, cols] : {std::pair<uint64_t, uint64_t>{37, 11}, {1, 1}, {3, 8}}) {
    Tensor bits(ctx, "bits", rows, cols, DType::U32);
    rt::Stream s(ctx);
    randomBits(s, {&key, 5}, bits);
    s.submitAndWait();
    const auto got = bits.downloadInts();
    for (uint64_t r = 0; r < rows; ++r)
      for (uint64_t c = 0; c < cols; ++c)
        ASSERT_EQ(static_cast<uint32_t>(got[r * cols + c]),
                  philoxTensorWord({2089 + 24601, 77}, r, c, 5, PhiloxPurpose::Bits))
            << "element " << r << "," << c;
  }
}

TEST_F(DropoutTest, MatchesReferenceBitExactlyOnAwkwardShapes) {
  for (auto [rows, cols] : {std::pair<uint64_t, uint64_t>{0, 5}, {1, 1}, {7, 13}, {100, 5}, {3, 512}}) {
    SCOPED_TRACE(std::to_string(rows) + "x" + std::to_string(cols));
    const auto in = test::randomFloats(rows * cols, 3 + cols);
    for (float p : {0.5f, 0.0f, 0.9f}) {
      const auto got = runDropout(in, rows, cols, 42, 3, 1, p);
      const auto want = dropoutReference(in, rows, cols, {42, 3}, 1, p);
      ASSERT_EQ(got.size(), want.size());
      EXPECT_EQ(0, std::memcmp(got.data(), want.data(), got.size() * 4)) << "p " << p;
    }
  }
}

TEST_F(DropoutTest, SameKeySameMaskOtherKeyOtherMask) {
  const std::vector<float> ones(64 * 33, 1.0f);
  const auto a = runDropout(ones, 64, 33, 7, 1);
  EXPECT_EQ(a, runDropout(ones, 64, 33, 7, 1)) << "a rerun must give the same mask";
  EXPECT_NE(a, runDropout(ones, 64, 33, 8, 1)) << "another seed";
  EXPECT_NE(a, runDropout(ones, 64, 33, 7, 2)) << "another step";
  EXPECT_NE(a, runDropout(ones, 64, 33, 7, 1, 9)) << "another layer stream";
}

TEST_F(DropoutTest, KeepRateAndInvertedScaling) {
  const uint64_t rows = 400, cols = 250;  // 100k elements
  const std::vector<float> ones(rows * cols, 1.0f);
  const auto y = runDropout(ones, rows, cols, 1234, 0);
  size_t kept = 0;
  for (float v : y) {
    ASSERT_TRUE(v == 0.0f || v == 2.0f) << v;
    kept += v == 2.0f;
  }
  const double rate = double(kept) / double(y.size());
  EXPECT_NEAR(rate, 0.5, 0.01);  // 6 standard deviations of a binomial over 100k draws
}

TEST_F(DropoutTest, BackwardUsesTheForwardMask) {
  auto& ctx = context();
  const uint64_t rows = 31, cols = 9;
  const auto in = test::randomFloats(rows * cols, 1), dy = test::randomFloats(rows * cols, 2);
  Tensor key = makePhiloxKey(ctx, "key", 99, 4);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, in), y(ctx, "y", rows, cols);
  Tensor tdy = Tensor::fromHost(ctx, "dy", rows, cols, dy), dx(ctx, "dx", rows, cols);
  rt::Stream s(ctx);
  const DropoutOptions options{0.5f, {&key, 2}};
  dropoutForward(s, x, y, options);
  dropoutBackward(s, tdy, dx, options);
  s.submitAndWait();
  const auto fy = y.download(), fdx = dx.download();
  for (size_t i = 0; i < fy.size(); ++i) {
    const bool kept = dropoutKeeps({99, 4}, 2, 0.5f, i / cols, i % cols);
    EXPECT_EQ(fy[i], kept ? in[i] * 2.0f : 0.0f) << i;
    EXPECT_EQ(fdx[i], kept ? dy[i] * 2.0f : 0.0f) << i;
  }
}

TEST_F(DropoutTest, StepBumpedOnTheDeviceKeyChangesTheMask) {
  auto& ctx = context();
  const std::vector<float> ones(40 * 6, 1.0f);
  Tensor x = Tensor::fromHost(ctx, "x", 40, 6, ones), y(ctx, "y", 40, 6);
  Tensor key = makePhiloxKey(ctx, "key", 5, 0);
  rt::Stream s(ctx);
  dropoutForward(s, x, y, {0.5f, {&key, 0}});
  s.submitAndWait();
  const auto first = y.download();
  setPhiloxKey(key, 5, 1);
  EXPECT_EQ(readPhiloxKey(key), (PhiloxKey{5, 1}));
  dropoutForward(s, x, y, {0.5f, {&key, 0}});
  s.submitAndWait();
  EXPECT_NE(first, y.download());
  EXPECT_EQ(y.download(), dropoutReference(ones, 40, 6, {5, 1}, 0, 0.5f));
}

TEST_F(DropoutTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 8, cols = 3;  // one vec4 per row: > 65,535 groups of 64
  Tensor x(ctx, "x", rows, cols), y(ctx, "y", rows, cols);
  Tensor key = makePhiloxKey(ctx, "key", 3, 3);
  rt::Stream s(ctx);
  fill(s, x, 1.0f);
  dropoutForward(s, x, y, {0.5f, {&key, 0}});
  s.submitAndWait();
  const auto got = y.download();
  for (uint64_t r : {uint64_t{0}, uint64_t{65535 * 64}, rows - 1})
    for (uint64_t c = 0; c < cols; ++c)
      EXPECT_EQ(got[r * cols + c], dropoutKeeps({3, 3}, 0, 0.5f, r, c) ? 2.0f : 0.0f) << r << "," << c;
}

TEST_F(DropoutTest, BadProbabilityAndKeyAreErrors) {
  auto& ctx = context();
  Tensor x(ctx, "x", 2, 2), y(ctx, "y", 2, 2);
  Tensor key = makePhiloxKey(ctx, "key", 1, 1);
  Tensor wrong_key(ctx, "not_a_key", 1, 2);
  rt::Stream s(ctx);
  EXPECT_THROW(dropoutForward(s, x, y, {1.0f, {&key, 0}}), InputError);
  EXPECT_THROW(dropoutForward(s, x, y, {-0.1f, {&key, 0}}), InputError);
  try {
    dropoutForward(s, x, y, {0.5f, {&wrong_key, 0}});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not_a_key"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::ops
