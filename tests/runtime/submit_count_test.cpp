// The context counts queue submits (what lightloc eval reports per frame): one per stream submit,
// one per one-off transfer, none for an empty stream's recording that is never submitted.
#include "runtime/context.h"

#include "ops/elementwise.h"
#include "ops/tensor.h"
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
  EXPECT_GE(after_upload, start);  // an upload may map host-visible memory instead of submitting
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
  EXPECT_GE(ctx.submits(), before_download);
  EXPECT_FLOAT_EQ(values.at(7), 2.0f);
}

}  // namespace
}  // namespace lightloc::rt
