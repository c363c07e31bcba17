// Additive Gaussian noise: reference match, statistics on 100k draws, only the first k columns,
// reproducibility per key, large grids, bad options.
#include "ops/noise.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/philox.h"
#include "ops/tensor/tensor.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class NoiseTest : public GpuTest {
 protected:
  // in + noise under {seed, step}, downloaded.
  std::vector<float> runNoise(const std::vector<float>& in, uint64_t rows, uint64_t cols, uint32_t seed, uint32_t step,
                              uint64_t noisy_cols, float sigma = 0.1f) {
    auto& ctx = context();
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, in), y(ctx, "y", rows, cols);
    Tensor key = makePhiloxKey(ctx, "key", seed, step);
    rt::Stream s(ctx);
    addGaussianNoise(s, x, y, {sigma, noisy_cols, {&key, 1}});
    s.submitAndWait();
    return y.download();
  }
};

TEST_F(NoiseTest, MatchesReferenceOnAwkwardShapes) {
  struct Case {
    uint64_t rows, cols, noisy;
  };
  for (const Case& c : {Case{0, 5, 3}, Case{1, 1, 1}, Case{9, 7, 3}, Case{20, 537, 25}, Case{5, 6, 0}}) {
    SCOPED_TRACE(std::to_string(c.rows) + "x" + std::to_string(c.cols) + " k " + std::to_string(c.noisy));
    const auto in = test::randomFloats(c.rows * c.cols, 4 + c.cols);
    const auto got = runNoise(in, c.rows, c.cols, 2089 + 24601, 6, c.noisy, 0.3f);
    NoiseOptions options{0.3f, c.noisy, {nullptr, 1}};
    test::expectClose(got, gaussianNoiseReference(in, c.rows, c.cols, {2089 + 24601, 6}, options), 1e-5, 1e-5, "noisy");
    for (uint64_t r = 0; r < c.rows; ++r)
      for (uint64_t col = c.noisy; col < c.cols; ++col)
        ASSERT_EQ(got[r * c.cols + col], in[r * c.cols + col]) << "column " << col << " must be untouched";
  }
}

TEST_F(NoiseTest, MeanAndStdOn100kDraws) {
  const uint64_t rows = 4000, cols = 25;  // 100k draws
  const std::vector<float> zeros(rows * cols, 0.0f);
  const auto noise = runNoise(zeros, rows, cols, 17, 0, cols);
  double sum = 0.0, sq = 0.0;
  for (float v : noise) sum += v;
  const double mean = sum / double(noise.size());
  for (float v : noise) sq += (v - mean) * (v - mean);
  const double stddev = std::sqrt(sq / double(noise.size() - 1));
  EXPECT_NEAR(mean, 0.0, 0.0015);   // 4.7 standard errors of the mean (0.1 / sqrt(1e5))
  EXPECT_NEAR(stddev, 0.1, 0.001);  // 4.5 standard errors of the std (0.1 / sqrt(2e5))
}

TEST_F(NoiseTest, ReproduciblePerKey) {
  const auto in = test::randomFloats(33 * 10, 8);
  const auto a = runNoise(in, 33, 10, 5, 2, 10);
  const auto b = runNoise(in, 33, 10, 5, 2, 10);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * 4)) << "same key: bit-identical";
  EXPECT_NE(a, runNoise(in, 33, 10, 5, 3, 10)) << "another step";
  EXPECT_NE(a, runNoise(in, 33, 10, 6, 2, 10)) << "another seed";
}

// A rank holding rows [a, b) of a batch draws exactly those rows' noise of the whole batch.
TEST_F(NoiseTest, FirstRowGivesTheWholeBatchsDraws) {
  auto& ctx = context();
  const uint64_t rows = 37, cols = 9, first = 11, part = 13;
  const auto in = test::randomFloats(rows * cols, 21);
  const auto whole = runNoise(in, rows, cols, 77, 4, 5);
  const std::vector<float> slice(in.begin() + long(first * cols), in.begin() + long((first + part) * cols));
  Tensor x = Tensor::fromHost(ctx, "x", part, cols, slice), y(ctx, "y", part, cols);
  Tensor key = makePhiloxKey(ctx, "key", 77, 4);
  NoiseOptions options{0.1f, 5, {&key, 1}};
  options.first_row = first;
  rt::Stream s(ctx);
  addGaussianNoise(s, x, y, options);
  s.submitAndWait();
  const auto got = y.download();
  ASSERT_EQ(0, std::memcmp(got.data(), whole.data() + first * cols, got.size() * 4)) << "rows 11-23 of the batch";
  options.random.key = nullptr;
  test::expectClose(got, gaussianNoiseReference(slice, part, cols, {77, 4}, options), 1e-5, 1e-5, "reference");
  EXPECT_NE(got, std::vector<float>(whole.begin(), whole.begin() + long(part * cols))) << "not the first rows' draws";
}

TEST_F(NoiseTest, InPlaceAndMoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 8, cols = 2;  // one vec4 per row: > 65,535 groups of 64
  Tensor x(ctx, "x", rows, cols);
  Tensor key = makePhiloxKey(ctx, "key", 3, 3);
  rt::Stream s(ctx);
  fill(s, x, 1.0f);
  addGaussianNoise(s, x, x, {0.5f, 1, {&key, 4}});
  s.submitAndWait();
  const auto got = x.download();
  for (uint64_t r : {uint64_t{0}, uint64_t{65535 * 64}, rows - 1}) {
    EXPECT_NEAR(got[r * cols], 1.0 + 0.5 * gaussianNoiseDraw({3, 3}, 4, r, 0), 1e-5) << r;
    EXPECT_EQ(got[r * cols + 1], 1.0f) << r;
  }
}

TEST_F(NoiseTest, BadOptionsAreErrors) {
  auto& ctx = context();
  Tensor x(ctx, "features", 2, 3), y(ctx, "y", 2, 3);
  Tensor key = makePhiloxKey(ctx, "key", 1, 1);
  rt::Stream s(ctx);
  EXPECT_THROW(addGaussianNoise(s, x, y, {-1.0f, 1, {&key, 0}}), InputError);
  EXPECT_THROW(addGaussianNoise(s, x, y, {NAN, 1, {&key, 0}}), InputError);
  try {
    addGaussianNoise(s, x, y, {0.1f, 4, {&key, 0}});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("features"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::ops
