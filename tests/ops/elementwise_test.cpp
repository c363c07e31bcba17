// Elementwise operators against the CPU reference, on awkward shapes, with chunking and determinism.
#include "ops/elementwise.h"

#include "base/error.h"
#include "tests/support/gpu_test.h"

#include <algorithm>
#include <cstring>

namespace lightloc::ops {
namespace {

using test::GpuTest;

class ElementwiseTest : public GpuTest {};

const std::pair<uint64_t, uint64_t> kElementwiseShapes[] = {{0, 5}, {1, 1}, {7, 3}, {13, 9}, {3, 513}, {1, 70001}};

TEST_F(ElementwiseTest, AddScaleAxpyMatchReference) {
  auto& ctx = context();
  for (auto [r, c] : kElementwiseShapes) {
    SCOPED_TRACE(std::to_string(r) + "x" + std::to_string(c));
    auto ha = test::randomFloats(r * c, 1), hb = test::randomFloats(r * c, 2);
    Tensor a = Tensor::fromHost(ctx, "a", r, c, ha), b = Tensor::fromHost(ctx, "b", r, c, hb);
    Tensor sum(ctx, "sum", r, c), scaled(ctx, "scaled", r, c), y = Tensor::fromHost(ctx, "y", r, c, hb);
    rt::Stream s(ctx);
    add(s, a, b, sum);
    scale(s, a, -2.5f, scaled);
    axpy(s, 0.75f, a, y);
    s.submitAndWait();
    test::expectClose(sum.download(), addReference(ha, hb), 1e-6, 1e-7, "add");
    test::expectClose(scaled.download(), scaleReference(ha, -2.5f), 1e-6, 1e-7, "scale");
    test::expectClose(y.download(), axpyReference(0.75f, ha, hb), 1e-6, 1e-7, "axpy");
  }
}

TEST_F(ElementwiseTest, FillAndCopy) {
  auto& ctx = context();
  for (auto [r, c] : kElementwiseShapes) {
    Tensor t(ctx, "t", r, c), u(ctx, "u", r, c);
    rt::Stream s(ctx);
    fill(s, t, 3.25f);
    copy(s, t, u);
    s.submitAndWait();
    EXPECT_EQ(u.download(), std::vector<float>(r * c, 3.25f));
  }
}

TEST_F(ElementwiseTest, InPlaceAddAliasesInput) {
  auto& ctx = context();
  auto ha = test::randomFloats(50 * 7, 3);
  Tensor a = Tensor::fromHost(ctx, "a", 50, 7, ha);
  rt::Stream s(ctx);
  add(s, a, a, a);
  s.submitAndWait();
  test::expectClose(a.download(), addReference(ha, ha), 1e-6, 1e-7, "a + a in place");
}

TEST_F(ElementwiseTest, OverMaxWorkgroupsAlongX) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 / 4 * 4 + 4;  // > 65,535 workgroups of 64 vec4: folded into y
  Tensor t(ctx, "big", rows, 4);
  rt::Stream s(ctx);
  fill(s, t, 1.5f);
  s.submitAndWait();
  auto v = t.download();
  EXPECT_EQ(v.front(), 1.5f);
  EXPECT_EQ(v.back(), 1.5f);
  EXPECT_EQ(std::count(v.begin(), v.end(), 1.5f), static_cast<long>(v.size()));
}

TEST_F(ElementwiseTest, ShapeMismatchIsAnError) {
  auto& ctx = context();
  Tensor a(ctx, "left", 3, 4), b(ctx, "right", 4, 3), out(ctx, "out", 3, 4);
  rt::Stream s(ctx);
  EXPECT_THROW(add(s, a, b, out), Error);
}

TEST_F(ElementwiseTest, Deterministic) {
  auto& ctx = context();
  auto ha = test::randomFloats(999, 9), hb = test::randomFloats(999, 10);
  Tensor a = Tensor::fromHost(ctx, "a", 333, 3, ha), b = Tensor::fromHost(ctx, "b", 333, 3, hb);
  Tensor o1(ctx, "o1", 333, 3), o2(ctx, "o2", 333, 3);
  rt::Stream s(ctx);
  add(s, a, b, o1);
  add(s, a, b, o2);
  s.submitAndWait();
  auto r1 = o1.download(), r2 = o2.download();
  EXPECT_EQ(0, std::memcmp(r1.data(), r2.data(), r1.size() * 4));
}

}  // namespace
}  // namespace lightloc::ops
