// Indirect dispatches (Stream::dispatchIndirect): the device reads the workgroup counts when the
// dispatch runs, so counts written earlier in the same stream (here by a fill, a transfer write)
// size it; a count of zero runs nothing; a counts view that cannot hold three uint32 is refused by
// name. runtime.sync_validation runs these too: the policy's barrier must cover the counts' read.
#include "runtime/stream.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"
#include "tests/support/gpu_test.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace lightloc::rt {
namespace {

// Mirrors `ElementwiseParams` in shaders/elementwise.comp (op 0: out = s).
struct FillParams {
  uint32_t count4, stride4, cols, op;
  float s;
};

class IndirectDispatchTest : public test::GpuTest {
 protected:
  // Fills `out` with `value` in the workgroups the counts at `args` name (64 texels a workgroup).
  void fillIndirect(Stream& s, ops::Tensor& out, const BufferView& args, float value) {
    const Pipeline& p = context().pipelines().get(
        {"elementwise", {BindingKind::TexelVec4, BindingKind::TexelVec4, BindingKind::Storage}, 20, {64}});
    FillParams params{static_cast<uint32_t>(out.bytes() / 16), static_cast<uint32_t>(out.stride() / 4),
                      static_cast<uint32_t>(out.cols()), 0, value};
    s.dispatchIndirect(p, {out.view(), out.view(), out.view()}, &params, args, "indirect fill");
  }

  // How many leading texels of `out` hold `value` (the rest must be 0).
  static uint64_t filledTexels(const std::vector<float>& got, float value) {
    uint64_t n = 0;
    while (n * 4 < got.size() && got[n * 4] == value) ++n;
    for (uint64_t i = n * 4; i < got.size(); ++i) EXPECT_EQ(got[i], 0.0f) << "element " << i;
    return n;
  }
};

TEST_F(IndirectDispatchTest, CountsUploadedOrWrittenInTheStreamSizeTheDispatch) {
  Context& ctx = context();
  ops::Tensor out(ctx, "out", 64, 64);  // 1,024 texels: 16 workgroups of 64
  ops::Tensor args(ctx, "args", 1, 3, ops::DType::I32);
  args.uploadInts(std::vector<int32_t>{5, 1, 1});
  {
    Stream s(ctx);
    s.fill(out.view(), 0u);
    fillIndirect(s, out, args.view(), 2.0f);
    s.submitAndWait();
  }
  EXPECT_EQ(filledTexels(out.download(), 2.0f), 5u * 64u);
  {
    Stream s(ctx);
    s.fill(out.view(), 0u);
    s.fill(args.view(), 0u);  // written by the device just before: the dispatch sees zero
    fillIndirect(s, out, args.view(), 3.0f);
    s.submitAndWait();
  }
  EXPECT_EQ(filledTexels(out.download(), 3.0f), 0u);
  {
    Stream s(ctx);
    s.fill(args.view(), 1u);  // (1, 1, 1): the first workgroup only
    fillIndirect(s, out, args.view(), 4.0f);
    s.submitAndWait();
  }
  EXPECT_EQ(filledTexels(out.download(), 4.0f), 64u);
}

TEST_F(IndirectDispatchTest, RefusesCountsThatDoNotHoldThreeValues) {
  Context& ctx = context();
  ops::Tensor out(ctx, "out", 4, 4);
  ops::Tensor args(ctx, "short counts", 1, 3, ops::DType::I32);
  BufferView two = args.view();
  two.size = 8;  // two uint32: no z count
  Stream s(ctx);
  try {
    fillIndirect(s, out, two, 1.0f);
    FAIL() << "expected the counts view to be refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("short counts"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::rt
