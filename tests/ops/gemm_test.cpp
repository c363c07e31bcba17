// GEMM against the double-precision reference: every transpose, awkward shapes, epilogues,
// chunking, more than 65,535 workgroups along one axis, determinism.
#include "ops/gemm.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "runtime/env.h"
#include "runtime/transfer.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <tuple>

namespace lightloc::ops {
namespace {

using test::GpuTest;

struct GemmCase {
  uint64_t m, n, k;
};

// Host shapes of A and B for a transpose.
std::pair<uint64_t, uint64_t> shapeA(Transpose t, const GemmCase& g) {
  return t == Transpose::TN ? std::make_pair(g.k, g.m) : std::make_pair(g.m, g.k);
}
std::pair<uint64_t, uint64_t> shapeB(Transpose t, const GemmCase& g) {
  return t == Transpose::NT ? std::make_pair(g.n, g.k) : std::make_pair(g.k, g.n);
}

class GemmTest : public GpuTest {
 protected:
  // Runs gemm on the device and the reference on the host, and compares.
  // TN and NT have two paths (their own kernel, and transpose + NN); unless told, both are checked.
  void check(Transpose t, GemmCase g, bool bias, bool relu, bool accumulate, GemmOptions options = {}) {
    GemmPath& path_option = t == Transpose::NT ? options.nt_path : options.tn_path;
    if (t != Transpose::NN && path_option == GemmPath::Auto) {
      for (GemmPath path : {GemmPath::Direct, GemmPath::Transpose}) {
        SCOPED_TRACE(path == GemmPath::Direct ? "direct kernel" : "transpose + NN");
        path_option = path;
        check(t, g, bias, relu, accumulate, options);
      }
      return;
    }
    SCOPED_TRACE(std::string(transposeName(t)) + " " + std::to_string(g.m) + "x" + std::to_string(g.n) + "x" +
                 std::to_string(g.k) + (bias ? " bias" : "") + (relu ? " relu" : "") + (accumulate ? " acc" : ""));
    auto [ar, ac] = shapeA(t, g);
    auto [br, bc] = shapeB(t, g);
    auto ha = test::randomFloats(ar * ac, 11 + g.m);
    auto hb = test::randomFloats(br * bc, 23 + g.n);
    auto hbias = test::randomFloats(g.n, 37);
    auto hc = test::randomFloats(g.m * g.n, 41);
    auto& ctx = context();
    Tensor a = Tensor::fromHost(ctx, "A", ar, ac, ha);
    Tensor b = Tensor::fromHost(ctx, "B", br, bc, hb);
    Tensor tb = Tensor::fromHost(ctx, "bias", 1, g.n, hbias);
    Tensor c = Tensor::fromHost(ctx, "C", g.m, g.n, hc);
    GemmEpilogue e;
    e.bias = bias ? &tb : nullptr;
    e.relu = relu;
    e.accumulate = accumulate;
    rt::Stream s(ctx);
    gemm(s, t, a, b, c, e, options);
    s.submitAndWait();
    std::vector<float> want = hc;
    gemmReference(t, g.m, g.n, g.k, ha, hb, want, bias ? &hbias : nullptr, relu, accumulate);
    test::expectClose(c.download(), want, 1e-4, 1e-4 * std::sqrt(double(g.k) + 1.0), "C");
  }
};

TEST_F(GemmTest, AwkwardShapesAllTransposes) {
  const GemmCase cases[] = {{1, 1, 1}, {7, 7, 7}, {3, 5, 13}, {513, 33, 7}, {12, 513, 9}, {25, 6, 130}, {2, 3, 1}};
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    for (const auto& g : cases) check(t, g, false, false, false);
  }
}

TEST_F(GemmTest, EmptyShapes) {
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    check(t, {0, 5, 3}, true, false, false);
    check(t, {4, 0, 3}, false, false, false);
    check(t, {5, 6, 0}, true, false, false);  // K = 0: C = bias
  }
}

TEST_F(GemmTest, BiasReluAccumulate) {
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    check(t, {37, 19, 11}, true, false, false);
    check(t, {37, 19, 11}, false, true, false);
    check(t, {37, 19, 11}, true, true, false);
    check(t, {37, 19, 11}, false, false, true);
    check(t, {37, 19, 11}, true, false, true);
  }
}

TEST_F(GemmTest, RowsOver65536) {
  check(Transpose::NN, {65536 + 5, 9, 6}, true, true, false);
  check(Transpose::NT, {65536 + 5, 9, 6}, false, false, false);
  check(Transpose::TN, {9, 10, 65536 + 7}, false, false, false);  // the weight-gradient form, long K
}

// lavapipe silently ends shader loops after 65,535 iterations: a long reduction must be split.
TEST_F(GemmTest, WeightGradientOverVeryLongReduction) { check(Transpose::TN, {4, 4, 300001}, false, false, false); }

TEST_F(GemmTest, MoreThan65535WorkgroupsAlongOneAxis) {
  const uint64_t tm = gemmTiles(context(), Transpose::NN).rows;
  const uint64_t m = 65535 * tm + 3 * tm + 1;  // the y grid must be folded into z
  ASSERT_GT((m + tm - 1) / tm, 65535u);
  check(Transpose::NN, {m, 4, 3}, true, false, false);
  const uint64_t tm_tn = gemmTiles(context(), Transpose::TN).rows;
  check(Transpose::TN, {65535 * tm_tn + 9, 4, 2}, false, false, false);
}

TEST_F(GemmTest, ChunkingRespectsBindingLimit) {
  GemmOptions small;
  small.max_binding_bytes = 4096;  // forces many chunks of rows (NN, NT) and of K (TN)
  check(Transpose::NN, {301, 17, 9}, true, true, false, small);
  check(Transpose::NT, {301, 17, 9}, true, false, false, small);
  check(Transpose::TN, {17, 9, 301}, true, false, false, small);
  check(Transpose::TN, {17, 9, 301}, false, false, true, small);
}

TEST_F(GemmTest, LinearLayerShapesAtSmallScale) {
  check(Transpose::NT, {1000, 67, 53}, true, true, false);
  check(Transpose::NN, {1000, 53, 67}, false, false, false);
  check(Transpose::TN, {67, 53, 1000}, false, false, false);
}

TEST_F(GemmTest, DeterministicBitIdentical) {
  auto& ctx = context();
  auto ha = test::randomFloats(300 * 70, 5), hb = test::randomFloats(70 * 90, 6);
  for (Transpose t : {Transpose::NN, Transpose::TN}) {
    Tensor a = t == Transpose::TN ? Tensor::fromHost(ctx, "A", 70, 300, ha) : Tensor::fromHost(ctx, "A", 300, 70, ha);
    Tensor b = t == Transpose::TN ? Tensor::fromHost(ctx, "B", 70, 90, hb) : Tensor::fromHost(ctx, "B", 70, 90, hb);
    const uint64_t m = 300;
    Tensor c1(ctx, "C1", m, 90), c2(ctx, "C2", m, 90);
    rt::Stream s(ctx);
    gemm(s, t, a, b, c1);
    s.submitAndWait();
    gemm(s, t, a, b, c2);
    s.submitAndWait();
    auto r1 = c1.download(), r2 = c2.download();
    ASSERT_EQ(r1.size(), r2.size());
    EXPECT_EQ(0, std::memcmp(r1.data(), r2.data(), r1.size() * 4)) << transposeName(t);
  }
}

TEST_F(GemmTest, PaddingColumnsStayZero) {
  auto& ctx = context();
  auto ha = test::randomFloats(5 * 3, 1), hb = test::randomFloats(3 * 5, 2), hbias = test::randomFloats(5, 3);
  Tensor a = Tensor::fromHost(ctx, "A", 5, 3, ha), b = Tensor::fromHost(ctx, "B", 3, 5, hb);
  Tensor bias = Tensor::fromHost(ctx, "bias", 1, 5, hbias);
  Tensor c(ctx, "C", 5, 5);
  rt::Stream s(ctx);
  gemm(s, Transpose::NN, a, b, c, {&bias, false, false});
  s.submitAndWait();
  std::vector<float> raw(5 * c.stride());
  rt::readBuffer(*c.view().buffer, 0, raw.data(), raw.size() * 4);
  for (uint64_t r = 0; r < 5; ++r)
    for (uint64_t col = 5; col < c.stride(); ++col) EXPECT_EQ(raw[r * c.stride() + col], 0.0f) << r << "," << col;
}

TEST_F(GemmTest, ShapeErrorsNameTheTensors) {
  auto& ctx = context();
  Tensor a(ctx, "activations", 4, 3), b(ctx, "weights", 5, 2), c(ctx, "out", 4, 2);
  rt::Stream s(ctx);
  try {
    gemm(s, Transpose::NN, a, b, c);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("activations"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("weights"), std::string::npos) << e.what();
  }
}

// Run by ctest a second time with LP_NATIVE_VECTOR_WIDTH=512, where lavapipe's subgroups are 16
// lanes wide; LIGHTLOC_EXPECT_SUBGROUP makes sure the variant really ran that way.
TEST_F(GemmTest, ExpectedSubgroupSize) {
  auto expected = rt::getEnv("LIGHTLOC_EXPECT_SUBGROUP");
  if (expected) {
    EXPECT_EQ(context().limits().subgroup_size, std::stoul(*expected));
  } else {
    EXPECT_GE(context().limits().subgroup_size, 1u);
  }
}

}  // namespace
}  // namespace lightloc::ops
