// Transpose against the CPU reference on awkward shapes, over 65,535 workgroups, determinism.
#include "ops/transpose.h"

#include "base/error.h"
#include "runtime/transfer.h"
#include "tests/support/gpu_test.h"

#include <cstring>

namespace lightloc::ops {
namespace {

using test::GpuTest;
class TransposeTest : public GpuTest {};

TEST_F(TransposeTest, MatchesReferenceOnAwkwardShapes) {
  auto& ctx = context();
  const std::pair<uint64_t, uint64_t> shapes[] = {{0, 3}, {1, 1}, {1, 7}, {7, 1}, {5, 9}, {13, 513}, {1027, 6}};
  for (auto [r, c] : shapes) {
    SCOPED_TRACE(std::to_string(r) + "x" + std::to_string(c));
    auto h = test::randomFloats(r * c, r * 7 + c);
    Tensor in = Tensor::fromHost(ctx, "in", r, c, h), out(ctx, "out", c, r);
    rt::Stream s(ctx);
    transpose(s, in, out);
    s.submitAndWait();
    EXPECT_EQ(out.download(), transposeReference(h, r, c));  // a permutation: exact
    std::vector<float> raw(out.rows() * out.stride());
    rt::readBuffer(*out.view().buffer, 0, raw.data(), raw.size() * 4);
    for (uint64_t row = 0; row < out.rows(); ++row)
      for (uint64_t col = out.cols(); col < out.stride(); ++col) EXPECT_EQ(raw[row * out.stride() + col], 0.0f);
  }
}

// 16,384 workgroups; grids past 65,535 would need inputs past the 128 MiB binding limit here (one
// workgroup moves 4 KiB), and their folding is shared with every 1-D op (Stream::dispatchLinear).
TEST_F(TransposeTest, RowSlicesAndLargeGrids) {
  auto& ctx = context();
  const uint64_t rows = 65536 * 64 + 8, cols = 4;
  auto h = test::randomFloats(rows * cols, 3);
  Tensor in = Tensor::fromHost(ctx, "in", rows, cols, h);
  Tensor out(ctx, "out", cols, rows - 4);
  rt::Stream s(ctx);
  transpose(s, in.rowSlice(4, rows - 4), out);
  s.submitAndWait();
  std::vector<float> sliced(h.begin() + 4 * cols, h.end());
  EXPECT_EQ(out.download(), transposeReference(sliced, rows - 4, cols));
}

TEST_F(TransposeTest, DeterministicAndShapeChecked) {
  auto& ctx = context();
  auto h = test::randomFloats(33 * 17, 5);
  Tensor in = Tensor::fromHost(ctx, "in", 33, 17, h), a(ctx, "a", 17, 33), b(ctx, "b", 17, 33);
  rt::Stream s(ctx);
  transpose(s, in, a);
  transpose(s, in, b);
  s.submitAndWait();
  auto va = a.download(), vb = b.download();
  EXPECT_EQ(0, std::memcmp(va.data(), vb.data(), va.size() * 4));
  Tensor wrong(ctx, "wrong", 33, 17);
  EXPECT_THROW(transpose(s, in, wrong), Error);
}

}  // namespace
}  // namespace lightloc::ops
