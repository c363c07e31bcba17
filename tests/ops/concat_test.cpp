// Column concatenation and its split backward: reference match on awkward widths, round trip,
// finite differences, large grids, shape errors.
#include "ops/concat.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/tensor/tensor.h"
#include "tests/support/finite_difference.h"
#include "tests/support/gpu_test.h"

#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class ConcatTest : public GpuTest {};

TEST_F(ConcatTest, JoinAndSplitMatchReferenceOnAwkwardWidths) {
  auto& ctx = context();
  struct Case {
    uint64_t rows, a_cols, b_cols;
  };
  for (const Case& c :
       {Case{0, 3, 4}, Case{1, 1, 1}, Case{9, 25, 512}, Case{7, 3, 5}, Case{4, 0, 6}, Case{5, 6, 0}, Case{3, 4, 4}}) {
    SCOPED_TRACE(std::to_string(c.rows) + " x [" + std::to_string(c.a_cols) + " | " + std::to_string(c.b_cols) + "]");
    const auto ha = test::randomFloats(c.rows * c.a_cols, 1), hb = test::randomFloats(c.rows * c.b_cols, 2);
    Tensor a = Tensor::fromHost(ctx, "a", c.rows, c.a_cols, ha), b = Tensor::fromHost(ctx, "b", c.rows, c.b_cols, hb);
    Tensor joined(ctx, "joined", c.rows, c.a_cols + c.b_cols);
    Tensor da(ctx, "da", c.rows, c.a_cols), db(ctx, "db", c.rows, c.b_cols);
    rt::Stream s(ctx);
    concatColumns(s, a, b, joined);
    splitColumns(s, joined, &da, &db);
    s.submitAndWait();
    EXPECT_EQ(joined.download(), concatReference(ha, hb, c.rows, c.a_cols, c.b_cols));
    EXPECT_EQ(da.download(), ha);
    EXPECT_EQ(db.download(), hb);
  }
}

TEST_F(ConcatTest, SplitWithOneSideOnlyAndSlices) {
  auto& ctx = context();
  const uint64_t rows = 6, cols = 11;
  const auto h = test::randomFloats(rows * cols, 3);
  Tensor in = Tensor::fromHost(ctx, "in", rows, cols, h);
  Tensor right(ctx, "right", rows, 8), middle(ctx, "middle", rows, 5);
  rt::Stream s(ctx);
  splitColumns(s, in, nullptr, &right);
  sliceColumns(s, in, 2, middle);
  s.submitAndWait();
  std::vector<float> want_right, want_middle;
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t c = 3; c < 11; ++c) want_right.push_back(h[r * cols + c]);
    for (uint64_t c = 2; c < 7; ++c) want_middle.push_back(h[r * cols + c]);
  }
  EXPECT_EQ(right.download(), want_right);
  EXPECT_EQ(middle.download(), want_middle);
}

TEST_F(ConcatTest, SplitIsTheGradientOfJoin) {
  auto& ctx = context();
  const uint64_t rows = 3, a_cols = 5, b_cols = 2;
  const auto ha = test::randomFloats(rows * a_cols, 1), hb = test::randomFloats(rows * b_cols, 2);
  const auto w = test::randomFloats(rows * (a_cols + b_cols), 3);
  std::vector<float> params = ha;
  params.insert(params.end(), hb.begin(), hb.end());
  auto loss = [&](const std::vector<float>& p) {
    Tensor a = Tensor::fromHost(ctx, "a", rows, a_cols, std::vector<float>(p.begin(), p.begin() + rows * a_cols));
    Tensor b = Tensor::fromHost(ctx, "b", rows, b_cols, std::vector<float>(p.begin() + rows * a_cols, p.end()));
    Tensor out(ctx, "out", rows, a_cols + b_cols);
    rt::Stream s(ctx);
    concatColumns(s, a, b, out);
    s.submitAndWait();
    return test::weightedSum(out.download(), w);
  };
  const auto numeric = test::numericGradient(loss, params);
  Tensor dout = Tensor::fromHost(ctx, "dout", rows, a_cols + b_cols, w);
  Tensor da(ctx, "da", rows, a_cols), db(ctx, "db", rows, b_cols);
  rt::Stream s(ctx);
  splitColumns(s, dout, &da, &db);
  s.submitAndWait();
  std::vector<float> analytic = da.download();
  for (float v : db.download()) analytic.push_back(v);
  size_t worst = 0;
  EXPECT_TRUE(test::gradientsMatch(analytic, numeric, 1e-3, 1e-3, &worst)) << "parameter " << worst;
}

TEST_F(ConcatTest, MoreThan65535Workgroups) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 4;  // one output vec4 per row: > 65,535 groups of 64
  Tensor a(ctx, "a", rows, 1), b(ctx, "b", rows, 2), out(ctx, "out", rows, 3);
  rt::Stream s(ctx);
  fill(s, a, 1.0f);  // b stays zero: the output's first column proves every row was written
  concatColumns(s, a, b, out);
  s.submitAndWait();
  const auto got = out.download();
  for (uint64_t r : {uint64_t{0}, uint64_t{65535 * 64}, rows - 1}) {
    EXPECT_EQ(got[r * 3], 1.0f) << r;
    EXPECT_EQ(got[r * 3 + 1], 0.0f) << r;
  }
}

TEST_F(ConcatTest, ShapeErrorsNameTheTensors) {
  auto& ctx = context();
  Tensor a(ctx, "class_channels", 4, 3), b(ctx, "encoder_features", 5, 2), out(ctx, "regressor_input", 4, 5);
  rt::Stream s(ctx);
  try {
    concatColumns(s, a, b, out);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("encoder_features"), std::string::npos) << e.what();
  }
  Tensor wide(ctx, "wide", 4, 9);
  EXPECT_THROW(sliceColumns(s, out, 1, wide), Error);
  EXPECT_THROW(splitColumns(s, out, &a, &wide), Error);
}

}  // namespace
}  // namespace lightloc::ops
