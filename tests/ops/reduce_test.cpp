// Row and column sums against the double-precision reference; determinism.
#include "ops/reduce.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class ReduceTest : public GpuTest {};

TEST_F(ReduceTest, ColumnSumsAwkwardShapes) {
  auto& ctx = context();
  const std::pair<uint64_t, uint64_t> shapes[] = {{0, 3}, {1, 1}, {7, 5}, {257, 9}, {65536 + 11, 6}, {300, 513}};
  for (auto [r, c] : shapes) {
    SCOPED_TRACE(std::to_string(r) + "x" + std::to_string(c));
    auto h = test::randomFloats(r * c, r + c);
    Tensor in = Tensor::fromHost(ctx, "in", r, c, h), out(ctx, "out", 1, c);
    rt::Stream s(ctx);
    sumColumns(s, in, out);
    s.submitAndWait();
    test::expectClose(out.download(), sumColumnsReference(h, r, c), 1e-5, 1e-5 * std::sqrt(double(r) + 1), "colsum");
  }
}

TEST_F(ReduceTest, RowSumsAwkwardShapes) {
  auto& ctx = context();
  const std::pair<uint64_t, uint64_t> shapes[] = {{1, 1}, {7, 5}, {70000, 3}, {9, 1027}};
  for (auto [r, c] : shapes) {
    SCOPED_TRACE(std::to_string(r) + "x" + std::to_string(c));
    auto h = test::randomFloats(r * c, r * 3 + c);
    Tensor in = Tensor::fromHost(ctx, "in", r, c, h), out(ctx, "out", 1, r);
    rt::Stream s(ctx);
    sumRows(s, in, out);
    s.submitAndWait();
    test::expectClose(out.download(), sumRowsReference(h, r, c), 1e-5, 1e-5 * std::sqrt(double(c) + 1), "rowsum");
  }
}

TEST_F(ReduceTest, ColumnSumsDeterministic) {
  auto& ctx = context();
  auto h = test::randomFloats(5000 * 7, 4);
  Tensor in = Tensor::fromHost(ctx, "in", 5000, 7, h), o1(ctx, "o1", 1, 7), o2(ctx, "o2", 1, 7);
  rt::Stream s(ctx);
  sumColumns(s, in, o1);
  sumColumns(s, in, o2);
  s.submitAndWait();
  auto a = o1.download(), b = o2.download();
  EXPECT_EQ(0, std::memcmp(a.data(), b.data(), a.size() * 4));
}

TEST_F(ReduceTest, WrongOutputShapeIsAnError) {
  auto& ctx = context();
  Tensor in(ctx, "grad", 10, 4), out(ctx, "bias_grad", 1, 5);
  rt::Stream s(ctx);
  EXPECT_THROW(sumColumns(s, in, out), Error);
}

}  // namespace
}  // namespace lightloc::ops
