// The stream owns the lifetimes of what it records (runtime/stream.h, LIFETIMES): tensors dropped
// right after recording still compute the right result, and the stream lets go of them once the
// submit has completed, holding each buffer once however many commands bind it.
#include "runtime/stream.h"

#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/tensor/tensor.h"
#include "runtime/buffer.h"
#include "tests/support/gpu_test.h"

#include <gtest/gtest.h>

#include <memory>
#include <vector>

namespace lightloc::rt {
namespace {

using test::GpuTest;
using test::randomFloats;

class StreamLifetimeTest : public GpuTest {};

// Allocates and fills tensors of the given shapes with garbage, so that the sub-allocator hands
// out (and the host overwrites) any range that a dropped tensor gave back.
std::vector<ops::Tensor> clobber(Context& ctx, const std::vector<std::pair<uint64_t, uint64_t>>& shapes) {
  std::vector<ops::Tensor> out;
  for (const auto& [rows, cols] : shapes) {
    out.push_back(ops::Tensor::fromHost(ctx, "clobber", rows, cols, std::vector<float>(rows * cols, 1e30f)));
  }
  return out;
}

// GEMM -> scale -> add -> copy, every input, intermediate and output a temporary destroyed right
// after recording; only the copy's target survives. With the old raw-pointer views and no
// keepAlive, the Buffer destructors would destroy VkBuffers that the unsubmitted command buffer
// binds and give their memory back to the sub-allocator, where the clobber tensors below take it
// and overwrite it from the host before the GPU runs. Checked by disabling Stream::retain(): the
// layer reports the recording of an invalidated command buffer (any message fails the test) and
// lavapipe then crashes in the submit; a driver that did not would compute from garbage. With the
// stream holding the owners, none of it is freed before the fence wait.
TEST_F(StreamLifetimeTest, TensorsDroppedAfterRecordingStillComputeTheResult) {
  Context& ctx = context();
  const uint64_t m = 37, k = 29, n = 19;
  const auto a = randomFloats(m * k, 1), b = randomFloats(k * n, 2), e = randomFloats(m * n, 3);
  ops::Tensor kept(ctx, "kept", m, n);
  Stream s(ctx);
  {
    const ops::Tensor ta = ops::Tensor::fromHost(ctx, "a", m, k, a);
    const ops::Tensor tb = ops::Tensor::fromHost(ctx, "b", k, n, b);
    const ops::Tensor te = ops::Tensor::fromHost(ctx, "e", m, n, e);
    ops::Tensor c(ctx, "c", m, n), d(ctx, "d", m, n), sum(ctx, "sum", m, n);
    ops::gemm(s, ops::Transpose::NN, ta, tb, c);
    ops::scale(s, c, 0.5f, d);
    ops::add(s, d, te, sum);
    ops::copy(s, sum, kept);
    EXPECT_GE(s.retainedBuffers(), 7u);
  }
  const auto garbage = clobber(ctx, {{m, k}, {k, n}, {m, n}, {m, n}, {m, n}, {m, n}});
  s.submitAndWait();

  std::vector<float> want(m * n, 0.0f);
  ops::gemmReference(ops::Transpose::NN, m, n, k, a, b, want);
  want = ops::addReference(ops::scaleReference(want, 0.5f), e);
  test::expectClose(kept.download(), want, 1e-5, 1e-5, "gemm, scale, add of dropped tensors");
}

// The stream's hold ends with the submit's fence wait, not before (a weak_ptr to the buffer of a
// dropped tensor lives until submitAndWait() returns) and not later (it has expired then).
TEST_F(StreamLifetimeTest, ReleasesTheBuffersAfterTheSubmit) {
  Context& ctx = context();
  Stream s(ctx);
  std::weak_ptr<Buffer> watched;
  {
    ops::Tensor t(ctx, "dropped", 8, 8);
    watched = t.view().owner;
    ops::fill(s, t, 3.0f);
  }
  EXPECT_FALSE(watched.expired()) << "the recorded fill still needs the buffer";
  EXPECT_EQ(s.retainedBuffers(), 1u);
  s.submitAndWait();
  EXPECT_TRUE(watched.expired()) << "the stream held the buffer past the submit";
  EXPECT_EQ(s.retainedBuffers(), 0u);
}

// A thousand commands over two tensors hold two owners, one each.
TEST_F(StreamLifetimeTest, HoldsEachBufferOncePerSubmit) {
  Context& ctx = context();
  ops::Tensor a(ctx, "a", 4, 4), b(ctx, "b", 4, 4);
  Stream s(ctx);
  for (int i = 0; i < 500; ++i) {
    ops::add(s, a, b, a);
    s.copy(a.rowView(1, 2), b.rowView(2, 2));  // row views of the same buffers
  }
  EXPECT_EQ(s.retainedBuffers(), 2u);
  EXPECT_EQ(a.memoryHandles(), 2) << "the tensor and the stream's one hold";
  s.submitAndWait();
  EXPECT_EQ(a.memoryHandles(), 1);
}

// A stream destroyed with a recording it never submitted lets go of what it held.
TEST_F(StreamLifetimeTest, DestroyingAnUnsubmittedStreamReleasesItsBuffers) {
  Context& ctx = context();
  std::weak_ptr<Buffer> watched;
  {
    Stream s(ctx);
    ops::Tensor t(ctx, "dropped", 8, 8);
    watched = t.view().owner;
    ops::fill(s, t, 1.0f);
  }
  EXPECT_TRUE(watched.expired());
}

// A borrowed view binds a Buffer no shared_ptr holds; the stream holds nothing for it.
TEST_F(StreamLifetimeTest, BorrowedViewsAreNotHeld) {
  Context& ctx = context();
  Buffer buffer(ctx, 64, "borrowed");
  Stream s(ctx);
  s.fill(BufferView::borrowed(buffer, 0, 64), 0x3F800000u);  // 1.0f
  EXPECT_EQ(s.retainedBuffers(), 0u);
  s.submitAndWait();
  ops::Tensor t(ctx, "t", 1, 16);
  s.copy(BufferView::borrowed(buffer, 0, 64), t.view());
  s.submitAndWait();
  EXPECT_EQ(t.download(), std::vector<float>(16, 1.0f));
}

}  // namespace
}  // namespace lightloc::rt
