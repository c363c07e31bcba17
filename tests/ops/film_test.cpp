// FiLM forward/backward: reference match on awkward shapes, finite differences, a grid beyond
// 65,535 workgroups, determinism and shape errors.
#include "ops/film.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class FilmTest : public GpuTest {};

TEST_F(FilmTest, ForwardAndBackwardMatchReferenceOnAwkwardShapes) {
  auto& ctx = context();
  struct Case {
    uint64_t rows, cols;
  };
  for (const Case& c : {Case{0, 3}, Case{1, 1}, Case{7, 5}, Case{3, 4}, Case{9, 13}, Case{2, 64}}) {
    SCOPED_TRACE(std::to_string(c.rows) + " x " + std::to_string(c.cols));
    const auto hx = test::randomFloats(c.rows * c.cols, 1), hgb = test::randomFloats(c.rows * 2 * c.cols, 2);
    const auto hdy = test::randomFloats(c.rows * c.cols, 3);
    Tensor x = Tensor::fromHost(ctx, "x", c.rows, c.cols, hx),
           gb = Tensor::fromHost(ctx, "gb", c.rows, 2 * c.cols, hgb);
    Tensor dy = Tensor::fromHost(ctx, "dy", c.rows, c.cols, hdy);
    Tensor y(ctx, "y", c.rows, c.cols), dx(ctx, "dx", c.rows, c.cols), dgb(ctx, "dgb", c.rows, 2 * c.cols);
    rt::Stream s(ctx);
    filmForward(s, x, gb, y);
    filmBackward(s, dy, x, gb, &dx, &dgb);
    s.submitAndWait();
    const FilmGradients want = filmBackwardReference(hdy, hx, hgb, c.rows, c.cols);
    test::expectClose(y.download(), filmReference(hx, hgb, c.rows, c.cols), 1e-6, 1e-6, "y");
    test::expectClose(dx.download(), want.dx, 1e-6, 1e-6, "dx");
    test::expectClose(dgb.download(), want.dgb, 1e-6, 1e-6, "dgb");
  }
}

TEST_F(FilmTest, BackwardMatchesFiniteDifferences) {
  auto& ctx = context();
  const uint64_t rows = 3, cols = 5;
  const auto hx = test::randomFloats(rows * cols, 4), hgb = test::randomFloats(rows * 2 * cols, 5);
  const auto w = test::randomFloats(rows * cols, 6);
  std::vector<float> params = hx;
  params.insert(params.end(), hgb.begin(), hgb.end());
  auto loss = [&](const std::vector<float>& p) {
    Tensor x = Tensor::fromHost(ctx, "x", rows, cols, std::vector<float>(p.begin(), p.begin() + rows * cols));
    Tensor gb = Tensor::fromHost(ctx, "gb", rows, 2 * cols, std::vector<float>(p.begin() + rows * cols, p.end()));
    Tensor y(ctx, "y", rows, cols);
    rt::Stream s(ctx);
    filmForward(s, x, gb, y);
    s.submitAndWait();
    return test::weightedSum(y.download(), w);
  };
  const auto numeric = test::numericGradient(loss, params);
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, hx), gb = Tensor::fromHost(ctx, "gb", rows, 2 * cols, hgb);
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, w);
  Tensor dx(ctx, "dx", rows, cols), dgb(ctx, "dgb", rows, 2 * cols);
  rt::Stream s(ctx);
  filmBackward(s, dy, x, gb, &dx, &dgb);
  s.submitAndWait();
  std::vector<float> analytic = dx.download();
  for (float v : dgb.download()) analytic.push_back(v);
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 1e-3, 1e-3, &worst)) << "parameter " << worst;
}

TEST_F(FilmTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 / 4 + 3;  // 4 output floats per row: > 65,535 groups of 64
  Tensor x(ctx, "x", rows, 1), gb(ctx, "gb", rows, 2), y(ctx, "y", rows, 1);
  rt::Stream s(ctx);
  fill(s, x, 2.0f);
  fill(s, gb, 0.5f);  // y = 2 * 1.5 + 0.5
  filmForward(s, x, gb, y);
  s.submitAndWait();
  const auto got = y.download();
  for (uint64_t r : {uint64_t{0}, uint64_t{65535 * 16}, rows - 1}) EXPECT_EQ(got[r], 3.5f) << r;
}

TEST_F(FilmTest, Deterministic) {
  auto& ctx = context();
  const uint64_t rows = 33, cols = 19;
  Tensor x = Tensor::fromHost(ctx, "x", rows, cols, test::randomFloats(rows * cols, 7));
  Tensor gb = Tensor::fromHost(ctx, "gb", rows, 2 * cols, test::randomFloats(rows * 2 * cols, 8));
  Tensor dy = Tensor::fromHost(ctx, "dy", rows, cols, test::randomFloats(rows * cols, 9));
  std::vector<float> first[2];
  for (int run = 0; run < 2; ++run) {
    Tensor y(ctx, "y", rows, cols), dgb(ctx, "dgb", rows, 2 * cols);
    rt::Stream s(ctx);
    filmForward(s, x, gb, y);
    filmBackward(s, dy, x, gb, nullptr, &dgb);
    s.submitAndWait();
    std::vector<float> all = y.download();
    for (float v : dgb.download()) all.push_back(v);
    first[run] = all;
  }
  ASSERT_EQ(first[0].size(), first[1].size());
  EXPECT_EQ(std::memcmp(first[0].data(), first[1].data(), first[0].size() * sizeof(float)), 0);
}

TEST_F(FilmTest, ShapeErrorsNameTheTensors) {
  auto& ctx = context();
  Tensor x(ctx, "features", 4, 3), gb(ctx, "hyper_output", 4, 5), y(ctx, "modulated", 4, 3);
  rt::Stream s(ctx);
  try {
    filmForward(s, x, gb, y);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("hyper_output"), std::string::npos) << e.what();
  }
  Tensor good(ctx, "gb", 4, 6), short_y(ctx, "short", 3, 3);
  EXPECT_THROW(filmForward(s, x, good, short_y), Error);
  EXPECT_THROW(filmBackward(s, short_y, x, good, nullptr, nullptr), Error);
}

}  // namespace
}  // namespace lightloc::ops
