// The context counts queue submits (what lightloc eval reports per frame): one per stream submit,
// one per one-off transfer, none for an empty stream's recording that is never submitted.
#include "runtime/context.h"

#include "ops/elementwise.h"
#include "ops/tensor/tensor.h"
#include "runtime/stream.h"
#include "tests/support/gpu_test.h"

#include <gtest/gtest.h>

#include <vector>

namespace lightloc::rt {
namespace {

class SubmitCountTest : public test::GpuTest {};

TEST_F(SubmitCountTest, CountsEveryStreamSubmitAndTransfer) {
  Context& ctx = context();
  const uint64_t start = ctx.submits();
  const ops::Tensor a = ops::Tensor::fromHost(ctx, "a", 3, 5, std::vector<float>(15, 2.0f));
  const uint64_t after_upload = ctx.submits();
  // Host-visible memory is written through its mapping; other memory through one staging copy.
  const bool mapped = a.view().buffer->mapped() != nullptr;
  EXPECT_EQ(after_upload, start + (mapped ? 0 : 1));
  ops::Tensor b(ctx, "b", 3, 5);
  {
    Stream s(ctx);
    ops::scale(s, a, 0.5f, b);
    EXPECT_EQ(ctx.submits(), after_upload);  // recording submits nothing
    s.submitAndWait();
    EXPECT_EQ(ctx.submits(), after_upload + 1);
    EXPECT_EQ(s.totalSubmits(), 1u);
    ops::scale(s, b, 2.0f, b);
    s.submitAndWait();
    EXPECT_EQ(ctx.submits(), after_upload + 2);
  }
  const uint64_t before_download = ctx.submits();
  const std::vector<float> values = b.download();
  EXPECT_EQ(ctx.submits(), before_download + (mapped ? 0 : 1));
  EXPECT_FLOAT_EQ(values.at(7), 2.0f);
}

TEST_F(SubmitCountTest, MarksTimeStagesOfOneSubmit) {
  Context& ctx = context();
  const ops::Tensor a = ops::Tensor::fromHost(ctx, "a", 1000, 64, std::vector<float>(64000, 1.0f));
  ops::Tensor b(ctx, "b", 1000, 64);
  Stream s(ctx);
  if (ctx.limits().timestamp_period_ns <= 0.0f) {
    EXPECT_EQ(s.recordMark(), -1);  // a queue without timestamps says so
    return;
  }
  EXPECT_EQ(s.recordMark(), 0);
  ops::scale(s, a, 0.5f, b);
  EXPECT_EQ(s.recordMark(), 1);
  ops::scale(s, b, 2.0f, b);
  EXPECT_EQ(s.recordMark(), 2);
  const uint64_t before = ctx.submits();
  s.submitAndWait();
  EXPECT_EQ(ctx.submits(), before + 1) << "marks add no submit";
  const std::vector<double> marks = s.markMs();
  ASSERT_EQ(marks.size(), 3u);
  EXPECT_EQ(marks[0], 0.0);
  EXPECT_GE(marks[1], marks[0]);
  EXPECT_GE(marks[2], marks[1]);
  EXPECT_GT(marks[2], 0.0) << "two dispatches took no time";
  // The next submit starts its own marks.
  ops::scale(s, b, 2.0f, b);
  s.submitAndWait();
  EXPECT_TRUE(s.markMs().empty());
  EXPECT_EQ(s.recordMark(), 0);
  s.submitAndWait();
  EXPECT_EQ(s.markMs().size(), 1u);
}

}  // namespace
}  // namespace lightloc::rt
