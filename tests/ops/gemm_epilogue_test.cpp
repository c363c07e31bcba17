// The GEMM epilogues that fuse a Linear's backward: the ReLU mask on the product, the reduction
// sums of op(A) (the bias gradient), and C spread over several storage bindings in one dispatch.
// Each against the double-precision reference, on awkward shapes, through every TN path.
#include "ops/gemm.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

struct EpilogueShape {
  uint64_t m, n, k;
};

struct Outcome {
  std::vector<float> c, a_sums;
  size_t dispatches = 0;
};

class GemmEpilogueTest : public GpuTest {
 protected:
  // Runs one gemm with the requested epilogue parts, checks C (and a_sums) against the
  // reference, and returns what the device wrote.
  Outcome check(Transpose t, EpilogueShape g, bool use_mask, bool use_sums, bool accumulate, GemmOptions options = {}) {
    SCOPED_TRACE(std::string(transposeName(t)) + " " + std::to_string(g.m) + "x" + std::to_string(g.n) + "x" +
                 std::to_string(g.k) + (use_mask ? " mask" : "") + (use_sums ? " a_sums" : "") +
                 (accumulate ? " acc" : "") +
                 (t == Transpose::NT ? pathName(options.nt_path) : pathName(options.tn_path)));
    const uint64_t ar = t == Transpose::TN ? g.k : g.m, ac = t == Transpose::TN ? g.m : g.k;
    const uint64_t br = t == Transpose::NT ? g.n : g.k, bc = t == Transpose::NT ? g.k : g.n;
    auto ha = test::randomFloats(ar * ac, 3 + g.m), hb = test::randomFloats(br * bc, 5 + g.n);
    auto hmask = test::randomFloats(g.m * g.n, 7), hc = test::randomFloats(g.m * g.n, 9);
    auto hsums = test::randomFloats(g.m, 13);
    hmask[0] = 0.0f;  // exactly zero masks, as a ReLU output does
    auto& ctx = context();
    Tensor a = Tensor::fromHost(ctx, "A", ar, ac, ha), b = Tensor::fromHost(ctx, "B", br, bc, hb);
    Tensor mask = Tensor::fromHost(ctx, "mask", g.m, g.n, hmask), c = Tensor::fromHost(ctx, "C", g.m, g.n, hc);
    Tensor sums = Tensor::fromHost(ctx, "a_sums", 1, g.m, hsums);
    GemmEpilogue e;
    e.accumulate = accumulate;
    e.mask = use_mask ? &mask : nullptr;
    e.a_sums = use_sums ? &sums : nullptr;
    rt::Stream s(ctx);
    gemm(s, t, a, b, c, e, options);
    Outcome out;
    out.dispatches = s.pendingDispatches();
    s.submitAndWait();
    std::vector<float> want = hc;
    gemmReference(t, g.m, g.n, g.k, ha, hb, want, nullptr, false, accumulate, use_mask ? &hmask : nullptr);
    out.c = c.download();
    test::expectClose(out.c, want, 1e-4, 1e-4 * std::sqrt(double(g.k) + 1.0), "C");
    out.a_sums = sums.download();
    if (use_sums) {
      std::vector<float> want_sums = gemmASumsReference(t, g.m, g.k, ha);
      if (accumulate) {
        for (uint64_t i = 0; i < g.m; ++i) want_sums[i] += hsums[i];
      }
      test::expectClose(out.a_sums, want_sums, 1e-4, 1e-4 * std::sqrt(double(g.k) + 1.0), "a_sums");
    } else {
      EXPECT_EQ(out.a_sums, hsums) << "a_sums must be untouched when not requested";
    }
    return out;
  }

  static const char* pathName(GemmPath p) {
    return p == GemmPath::Direct ? " direct" : p == GemmPath::Transpose ? " transposed" : "";
  }

  // Every combination, and both paths of TN and NT.
  void checkAll(Transpose t, EpilogueShape g, GemmOptions options = {}) {
    for (bool mask : {false, true}) {
      for (bool sums : {false, true}) {
        for (bool acc : {false, true}) {
          if (t == Transpose::NN) {
            check(t, g, mask, sums, acc, options);
            continue;
          }
          for (GemmPath path : {GemmPath::Direct, GemmPath::Transpose}) {
            (t == Transpose::TN ? options.tn_path : options.nt_path) = path;
            check(t, g, mask, sums, acc, options);
          }
        }
      }
    }
  }
};

TEST_F(GemmEpilogueTest, MaskAndASumsOnAwkwardShapes) {
  const EpilogueShape shapes[] = {{1, 1, 1}, {7, 5, 3}, {37, 19, 11}, {17, 33, 130}, {5, 2, 1}};
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    for (const EpilogueShape& g : shapes) checkAll(t, g);
  }
}

TEST_F(GemmEpilogueTest, ASumsOverChunkedReductionAndRows) {
  GemmOptions small;
  small.max_binding_bytes = 4096;  // many row chunks (NN, NT) and reduction chunks (TN)
  checkAll(Transpose::NN, {301, 17, 9}, small);
  checkAll(Transpose::NT, {301, 17, 9}, small);
  checkAll(Transpose::TN, {17, 9, 301}, small);
  check(Transpose::TN, {9, 10, 65536 + 7}, true, true, false);  // the long weight-gradient reduction
}

TEST_F(GemmEpilogueTest, EmptyReductionGivesZeroSums) {
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    const Outcome out = check(t, {6, 5, 0}, false, true, false);
    for (float v : out.a_sums) EXPECT_EQ(v, 0.0f) << transposeName(t);
  }
}

// C larger than one storage binding: the subgroup kernel writes one binding a dispatch (one
// dispatch over several bindings measured 10 % slower on lavapipe), with the row sums, the
// accumulation and the mask rows of each dispatch in their place.
TEST_F(GemmEpilogueTest, OutputOverSeveralBindingsInRowDispatches) {
  GemmOptions limit;
  limit.max_binding_bytes = 64 * 1024;  // C of 1,000 x 40 floats = 160,000 bytes: three bindings or more
  limit.nt_path = GemmPath::Direct;     // the NT kernel itself (its transposed path is NN + a transpose)
  limit.kernel = rt::KernelFamily::Subgroup;
  for (Transpose t : {Transpose::NN, Transpose::NT}) {
    const Outcome out = check(t, {1000, 40, 12}, false, true, true, limit);
    EXPECT_GE(out.dispatches, 3u) << transposeName(t);
    EXPECT_LE(out.dispatches, 8u) << transposeName(t);
    const Outcome masked = check(t, {1000, 40, 12}, true, true, false, limit);  // the mask binds per dispatch too
    EXPECT_GE(masked.dispatches, 3u) << transposeName(t);
  }
}

// On CPU devices TN runs as transpose + NN in chunks of at most 4,096 reduction rows (two
// dispatches each), NT from 256 rows of C on as transpose of B + NN (two dispatches); other
// devices of the subgroup family keep the direct kernels (one dispatch). (The tiled family, the
// default on GPUs, has no such paths.)
TEST_F(GemmEpilogueTest, AutoPathsOnCpuDevicesTransposeForTheNnKernel) {
  GemmOptions subgroup;
  subgroup.kernel = rt::KernelFamily::Subgroup;
  const bool cpu = context().isLavapipe();
  EXPECT_EQ(check(Transpose::TN, {64, 8, 60}, false, true, false, subgroup).dispatches, cpu ? 2u : 1u);
  EXPECT_EQ(check(Transpose::TN, {600, 8, 20000}, false, true, false, subgroup).dispatches, cpu ? 10u : 1u);
  EXPECT_EQ(check(Transpose::NT, {300, 40, 12}, false, true, true, subgroup).dispatches, cpu ? 2u : 1u);
  EXPECT_EQ(check(Transpose::NT, {255, 40, 12}, false, true, true, subgroup).dispatches, 1u);
}

TEST_F(GemmEpilogueTest, DeterministicBitIdentical) {
  for (Transpose t : {Transpose::NN, Transpose::TN}) {
    const Outcome first = check(t, {300, 90, 70}, true, true, false);
    const Outcome second = check(t, {300, 90, 70}, true, true, false);
    ASSERT_EQ(first.c.size(), second.c.size());
    EXPECT_EQ(0, std::memcmp(first.c.data(), second.c.data(), first.c.size() * 4)) << transposeName(t);
    EXPECT_EQ(0, std::memcmp(first.a_sums.data(), second.a_sums.data(), first.a_sums.size() * 4)) << transposeName(t);
  }
}

TEST_F(GemmEpilogueTest, ShapeErrorsNameTheTensors) {
  auto& ctx = context();
  Tensor a(ctx, "dY", 8, 3), b(ctx, "X", 8, 5), c(ctx, "dW", 3, 5), bad_sums(ctx, "db", 1, 4), bad_mask(ctx, "m", 2, 5);
  rt::Stream s(ctx);
  for (int which = 0; which < 2; ++which) {
    GemmEpilogue e;
    if (which == 0) e.a_sums = &bad_sums;
    if (which == 1) e.mask = &bad_mask;
    try {
      gemm(s, Transpose::TN, a, b, c, e);
      FAIL() << "expected an error";
    } catch (const Error& err) {
      EXPECT_NE(std::string(err.what()).find(which == 0 ? "db" : "m "), std::string::npos) << err.what();
    }
  }
}

}  // namespace
}  // namespace lightloc::ops
