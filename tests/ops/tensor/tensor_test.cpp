// Tensor views: sub-tensors with their own row stride round-trip through upload/download, leave
// the neighbouring memory untouched, compose with rowSlice, bind in a dispatch (validation on),
// and refuse views outside the memory, empty or misaligned ones with an error naming the tensor.
#include "ops/tensor/tensor.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "tests/support/gpu_test.h"

#include <gmock/gmock.h>

#include <string>
#include <vector>

namespace lightloc::ops {
namespace {

using test::GpuTest;
using ::testing::HasSubstr;

class TensorTest : public GpuTest {};

constexpr uint64_t kAlign = kSubTensorAlignmentBytes / 4;  // floats

TEST_F(TensorTest, SubTensorRoundTripKeepsNeighboursAndPadding) {
  auto& ctx = context();
  const uint64_t total = 4 * kAlign;
  const std::vector<float> base = test::randomFloats(total, 1);
  Tensor flat = Tensor::fromHost(ctx, "flat", 1, total, base);
  // 5 x 7 rows padded to 8: 40 floats starting at element 64.
  Tensor sub = flat.subTensor(kAlign, 5, 7);
  EXPECT_EQ(sub.rows(), 5u);
  EXPECT_EQ(sub.cols(), 7u);
  EXPECT_EQ(sub.stride(), 8u);
  EXPECT_EQ(sub.bytes(), 5u * 8 * 4);
  EXPECT_EQ(sub.name(), "flat");
  EXPECT_TRUE(sub.isPartialView());
  EXPECT_FALSE(flat.isPartialView());
  EXPECT_EQ(flat.memoryHandles(), 2);

  // What the sub-tensor holds before any upload: the parent's floats, read with its own stride.
  std::vector<float> before = sub.download();
  for (uint64_t r = 0; r < 5; ++r) {
    for (uint64_t c = 0; c < 7; ++c) EXPECT_EQ(before[r * 7 + c], base[kAlign + r * 8 + c]);
  }

  const std::vector<float> data = test::randomFloats(5 * 7, 2);
  sub.upload(data);
  EXPECT_EQ(sub.download(), data);
  const std::vector<float> after = flat.download();
  for (uint64_t i = 0; i < total; ++i) {
    const bool inside = i >= kAlign && i < kAlign + 40;
    if (!inside) {
      EXPECT_EQ(after[i], base[i]) << "element " << i << " outside the sub-tensor changed";
      continue;
    }
    const uint64_t r = (i - kAlign) / 8, c = (i - kAlign) % 8;
    EXPECT_EQ(after[i], c < 7 ? data[r * 7 + c] : 0.0f) << "element " << i;  // padding written as zero
  }
}

TEST_F(TensorTest, SubTensorViewsAndSlicesUseItsOffsetAndStride) {
  auto& ctx = context();
  Tensor flat(ctx, "flat", 1, 3 * kAlign);
  Tensor sub = flat.subTensor(2 * kAlign, 3, 5);  // stride 8
  const rt::BufferView v = sub.view();
  EXPECT_EQ(v.offset, 2 * kAlign * 4);
  EXPECT_EQ(v.size, 3u * 8 * 4);
  const rt::BufferView rows = sub.rowView(1, 2);
  EXPECT_EQ(rows.offset, (2 * kAlign + 8) * 4);
  EXPECT_EQ(rows.size, 2u * 8 * 4);
  EXPECT_THROW(sub.rowView(2, 2), Error);

  const std::vector<float> data = test::randomFloats(15, 3);
  sub.upload(data);
  Tensor row2 = sub.rowSlice(2, 1);
  EXPECT_EQ(row2.stride(), 8u);
  EXPECT_EQ(row2.download(), std::vector<float>(data.begin() + 10, data.end()));

  // A sub-tensor of a 2-D tensor whose memory it fits in, and one of a sub-tensor.
  Tensor matrix(ctx, "matrix", 32, 8);  // 256 floats
  Tensor inner = matrix.subTensor(kAlign, 2, 64);
  EXPECT_EQ(inner.view().offset, kAlign * 4);
  Tensor nested = flat.subTensor(kAlign, 1, 2 * kAlign).subTensor(kAlign, 1, 4);
  EXPECT_EQ(nested.view().offset, 2 * kAlign * 4);
  EXPECT_EQ(nested.download(), std::vector<float>(data.begin(), data.begin() + 4));
}

TEST_F(TensorTest, KernelsReadAndWriteThroughSubTensors) {
  auto& ctx = context();
  const std::vector<float> base = test::randomFloats(3 * kAlign, 4);
  Tensor flat = Tensor::fromHost(ctx, "flat", 1, 3 * kAlign, base);
  // 5 x 10 with stride 12: 60 of each 64-float region, 4 floats of gap after each.
  Tensor a = flat.subTensor(0, 5, 10), b = flat.subTensor(kAlign, 5, 10), out = flat.subTensor(2 * kAlign, 5, 10);
  const std::vector<float> ha = test::randomFloats(50, 5), hb = test::randomFloats(50, 6);
  a.upload(ha);  // writes zero padding, as the tensor invariant wants
  b.upload(hb);
  rt::Stream stream(ctx);
  add(stream, a, b, out);
  stream.submitAndWait();
  const std::vector<float> got = out.download();
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], ha[i] + hb[i]) << "element " << i;
  const std::vector<float> after = flat.download();
  for (uint64_t region = 0; region < 3; ++region) {
    for (uint64_t i = region * kAlign + 60; i < (region + 1) * kAlign; ++i) {
      EXPECT_EQ(after[i], base[i]) << "gap element " << i << " changed";
    }
    for (uint64_t r = 0; r < 5; ++r) {
      for (uint64_t c = 10; c < 12; ++c) EXPECT_EQ(after[region * kAlign + r * 12 + c], 0.0f) << "padding";
    }
  }
}

TEST_F(TensorTest, SubTensorErrorsNameTheTensor) {
  auto& ctx = context();
  auto expectError = [](auto&& make, const char* tensor, const char* what) {
    try {
      make();
      ADD_FAILURE() << "no error for " << what;
    } catch (const Error& e) {
      EXPECT_THAT(e.what(), HasSubstr(std::string("'") + tensor + "'")) << what;
    }
  };
  Tensor flat(ctx, "arena.values", 1, 2 * kAlign);
  expectError([&] { (void)flat.subTensor(kAlign, 1, kAlign + 1); }, "arena.values", "past the end");
  expectError([&] { (void)flat.subTensor(2 * kAlign, 1, 1); }, "arena.values", "starting at the end");
  expectError([&] { (void)flat.subTensor(1ull << 60, 1, 1); }, "arena.values", "absurd first element");
  expectError([&] { (void)flat.subTensor(0, 1ull << 62, 4); }, "arena.values", "absurd rows");
  expectError([&] { (void)flat.subTensor(4, 1, 4); }, "arena.values", "misaligned");
  expectError([&] { (void)flat.subTensor(0, 0, 4); }, "arena.values", "empty");
  // 3 x 21 = 63 values fit in 64 floats, but the padded rows (3 x 24) do not.
  expectError([&] { (void)flat.subTensor(kAlign, 3, 21); }, "arena.values", "padded rows past the end");
  EXPECT_NO_THROW((void)flat.subTensor(kAlign, 2, 32));
  // Alignment counts in bytes of the buffer: a row slice at byte 256 can host a view, one at 16 cannot.
  Tensor wide(ctx, "wide", 4, 64);
  EXPECT_NO_THROW((void)wide.rowSlice(1, 3).subTensor(0, 1, 4));
  Tensor narrow(ctx, "narrow", 4, 4);
  expectError([&] { (void)narrow.rowSlice(1, 3).subTensor(0, 1, 4); }, "narrow", "misaligned row slice");
  EXPECT_THROW((void)Tensor().subTensor(0, 1, 1), Error);
}

}  // namespace
}  // namespace lightloc::ops
