// The tiled GEMM family (ops/gemm_tiled.h) against the double-precision reference on lavapipe:
// every transpose, several tiles (the NVIDIA 128 x 128 row included), split-K with its fixed-order
// reduce, the fused epilogues, empty shapes, chunked bindings, more than 65,535 workgroups along
// one axis, a reduction longer than lavapipe's loop cap, determinism, and the device-limit checks.
#include "ops/gemm_tiled.h"

#include "base/error.h"
#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/env.h"
#include "tests/support/gpu_test.h"

#include <cmath>
#include <cstring>
#include <string>

namespace lightloc::ops {
namespace {

using test::GpuTest;

struct TiledShape {
  uint64_t m, n, k;
};

// The CPU row of the tile table, the NVIDIA/AMD tile, and a narrow one with several threads per row.
const rt::GemmTile kSmall{32, 32, 8, 4, 4}, kBig{128, 128, 8, 8, 8}, kNarrow{16, 64, 4, 4, 8};

GemmOptions tiled(rt::GemmTile tile, uint32_t split_k) {
  GemmOptions o;
  o.kernel = rt::KernelFamily::Tiled;
  o.tile = tile;
  o.split_k = split_k;
  return o;
}

struct Parts {
  bool bias = false, relu = false, accumulate = false, mask = false, sums = false;
};

class GemmTiledTest : public GpuTest {
 protected:
  // Runs the product with `parts` of the epilogue, checks C (and a_sums) against the reference
  // and returns C as the device wrote it.
  std::vector<float> check(Transpose t, TiledShape g, Parts e, const GemmOptions& options) {
    SCOPED_TRACE(std::string(transposeName(t)) + " " + std::to_string(g.m) + "x" + std::to_string(g.n) + "x" +
                 std::to_string(g.k) + " tile " + std::to_string(options.tile.bm) + "x" +
                 std::to_string(options.tile.bn) + " split " + std::to_string(options.split_k) +
                 (e.bias ? " bias" : "") + (e.relu ? " relu" : "") + (e.accumulate ? " acc" : "") +
                 (e.mask ? " mask" : "") + (e.sums ? " a_sums" : ""));
    const uint64_t ar = t == Transpose::TN ? g.k : g.m, ac = t == Transpose::TN ? g.m : g.k;
    const uint64_t br = t == Transpose::NT ? g.n : g.k, bc = t == Transpose::NT ? g.k : g.n;
    auto ha = test::randomFloats(ar * ac, 3 + g.m), hb = test::randomFloats(br * bc, 5 + g.n);
    auto hbias = test::randomFloats(g.n, 7), hc = test::randomFloats(g.m * g.n, 9);
    auto hmask = test::randomFloats(g.m * g.n, 11), hsums = test::randomFloats(g.m, 13);
    if (!hmask.empty()) hmask[0] = 0.0f;  // exactly zero, as a ReLU output
    auto& ctx = context();
    Tensor a = Tensor::fromHost(ctx, "A", ar, ac, ha), b = Tensor::fromHost(ctx, "B", br, bc, hb);
    Tensor bias = Tensor::fromHost(ctx, "bias", 1, g.n, hbias), c = Tensor::fromHost(ctx, "C", g.m, g.n, hc);
    Tensor mask = Tensor::fromHost(ctx, "mask", g.m, g.n, hmask), sums = Tensor::fromHost(ctx, "a_sums", 1, g.m, hsums);
    GemmEpilogue ep;
    ep.bias = e.bias ? &bias : nullptr;
    ep.relu = e.relu;
    ep.accumulate = e.accumulate;
    ep.mask = e.mask ? &mask : nullptr;
    ep.a_sums = e.sums ? &sums : nullptr;
    rt::Stream s(ctx);
    gemm(s, t, a, b, c, ep, options);
    s.submitAndWait();
    std::vector<float> want = hc;
    gemmReference(t, g.m, g.n, g.k, ha, hb, want, e.bias ? &hbias : nullptr, e.relu, e.accumulate,
                  e.mask ? &hmask : nullptr);
    const std::vector<float> got = c.download();
    test::expectClose(got, want, 1e-4, 1e-4 * std::sqrt(double(g.k) + 1.0), "C");
    if (e.sums) {
      std::vector<float> want_sums = gemmASumsReference(t, g.m, g.k, ha);
      for (uint64_t i = 0; i < g.m && e.accumulate; ++i) want_sums[i] += hsums[i];
      test::expectClose(sums.download(), want_sums, 1e-4, 1e-4 * std::sqrt(double(g.k) + 1.0), "a_sums");
    } else {
      EXPECT_EQ(sums.download(), hsums) << "a_sums must be untouched when not requested";
    }
    return got;
  }
};

TEST_F(GemmTiledTest, AwkwardShapesEveryTransposeAndTile) {
  const TiledShape shapes[] = {{1, 1, 1}, {7, 7, 7}, {3, 5, 13}, {130, 33, 7}, {12, 131, 9}, {25, 6, 130}, {2, 3, 1}};
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    for (const auto& g : shapes) {
      for (const rt::GemmTile& tile : {kSmall, kNarrow}) check(t, g, {}, tiled(tile, 1));
      check(t, g, {}, tiled(kSmall, 3));  // split-K, clamped to the reduction's steps
    }
    // 256 threads with barriers are slow on lavapipe: the big tile on fewer shapes.
    for (const TiledShape& g : {TiledShape{1, 1, 1}, TiledShape{130, 33, 7}, TiledShape{12, 131, 9}})
      check(t, g, {}, tiled(kBig, 2));
  }
}

TEST_F(GemmTiledTest, EmptyShapes) {
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    check(t, {0, 5, 3}, {.bias = true}, tiled(kSmall, 0));
    check(t, {4, 0, 3}, {}, tiled(kSmall, 0));
    check(t, {5, 6, 0}, {.bias = true}, tiled(kSmall, 4));  // K = 0: C = bias, nothing to split
    check(t, {5, 6, 0}, {.accumulate = true, .sums = true}, tiled(kSmall, 0));
  }
}

// Each epilogue part in the kernel itself (no split) and in the split-K reduce.
TEST_F(GemmTiledTest, EpiloguesWithAndWithoutSplit) {
  const Parts all[] = {{.bias = true},
                       {.relu = true},
                       {.bias = true, .relu = true},
                       {.accumulate = true},
                       {.bias = true, .accumulate = true},
                       {.mask = true, .sums = true},
                       {.accumulate = true, .mask = true, .sums = true},
                       {.sums = true}};
  for (Transpose t : {Transpose::NN, Transpose::NT, Transpose::TN}) {
    for (const Parts& p : all) {
      check(t, {37, 19, 300}, p, tiled(kSmall, 1));
      check(t, {37, 19, 300}, p, tiled(kSmall, 5));
    }
  }
}

TEST_F(GemmTiledTest, SplitKChoice) {
  rt::DeviceDescription h100;
  h100.vk_type = VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU;
  h100.vendor_id = 0x10DE;
  const rt::KernelProfile nvidia = rt::kernelProfile(h100, "");
  // The weight gradient: 9 x 9 tiles of 128 x 128 would leave a big GPU idle, so K is split.
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 1074, 1074, 65536), 7u);
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 65536, 1074, 537), 1u) << "512 x 9 tiles fill the device";
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 1000, 1000, 200), 1u) << "slices shorter than 256 are not worth a slab";
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 1000, 1000, 8, 7), 1u) << "one step of BK cannot be split";
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 100, 100, 80, 7), 5u) << "10 steps in 7 slices: 5 slices of 2";
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 100, 100, 0, 7), 1u);
  // lavapipe's loop cap forces slices even where none were asked for (32,768 steps per slice).
  EXPECT_EQ(gemmSplitK(nvidia, kBig, 4, 4, 8ull * 32768 * 2 + 1, 1), 3u);
}

TEST_F(GemmTiledTest, SplitKIsBitIdenticalFromRunToRun) {
  auto& ctx = context();
  auto ha = test::randomFloats(3000 * 70, 5), hb = test::randomFloats(3000 * 90, 6);
  Tensor a = Tensor::fromHost(ctx, "A", 3000, 70, ha), b = Tensor::fromHost(ctx, "B", 3000, 90, hb);
  std::vector<float> runs[2];
  for (auto& r : runs) {
    Tensor c(ctx, "C", 70, 90);
    rt::Stream s(ctx);
    gemm(s, Transpose::TN, a, b, c, {}, tiled(kSmall, 6));
    EXPECT_EQ(s.pendingDispatches(), 2u) << "the split product and its fixed-order reduce";
    s.submitAndWait();
    r = c.download();
  }
  ASSERT_EQ(runs[0].size(), runs[1].size());
  EXPECT_EQ(0, std::memcmp(runs[0].data(), runs[1].data(), runs[0].size() * 4));
}

TEST_F(GemmTiledTest, RowsOver65536AndMoreThan65535Workgroups) {
  const rt::GemmTile one{4, 4, 4, 4, 4};  // one thread per workgroup: the grid is tall, the test quick
  check(Transpose::NN, {65535 * 4 + 9, 5, 6}, {.bias = true, .relu = true}, tiled(one, 1));
  check(Transpose::NT, {65536 + 5, 9, 6}, {}, tiled(kSmall, 1));
  check(Transpose::TN, {65535 * 4 + 9, 4, 3}, {}, tiled(one, 1));
}

// lavapipe silently ends shader loops after 65,535 iterations: a long reduction is sliced.
TEST_F(GemmTiledTest, ReductionLongerThanTheLoopCap) {
  const rt::GemmTile deep{4, 4, 4, 4, 4};  // 4 per step: 300,001 values are 75,001 steps
  check(Transpose::TN, {4, 4, 300001}, {.sums = true}, tiled(deep, 1));
  check(Transpose::NN, {3, 5, 300001}, {}, tiled(deep, 1));
}

TEST_F(GemmTiledTest, ChunkingRespectsBindingLimit) {
  for (uint32_t split : {1u, 4u}) {
    GemmOptions small = tiled(kSmall, split);
    small.max_binding_bytes = 4096;  // rows of NN/NT over several bindings and dispatches; TN chunks of K
    check(Transpose::NN, {301, 17, 9}, {.bias = true, .relu = true, .mask = true, .sums = true}, small);
    check(Transpose::NT, {301, 17, 9}, {.bias = true, .sums = true}, small);
    check(Transpose::TN, {17, 9, 301}, {.bias = true, .mask = true, .sums = true}, small);
    check(Transpose::TN, {17, 9, 301}, {.accumulate = true, .sums = true}, small);
  }
}

TEST_F(GemmTiledTest, TilesBeyondTheDeviceAreRefusedByName) {
  auto& ctx = context();
  Tensor a(ctx, "A", 4, 4), b(ctx, "B", 4, 4), c(ctx, "activations", 4, 4);
  rt::Stream s(ctx);
  const uint32_t side = 4 * 64;  // 64 x 64 threads: more than any device's workgroup
  try {
    gemm(s, Transpose::NN, a, b, c, {}, tiled({side, side, 4, 4, 4}, 1));
    FAIL() << "expected a device error";
  } catch (const DeviceError& e) {
    EXPECT_NE(std::string(e.what()).find("activations"), std::string::npos) << e.what();
  }
  EXPECT_THROW(gemm(s, Transpose::NN, a, b, c, {}, tiled({32, 32, 8, 3, 4}, 1)), Error) << "TM not a multiple of 4";
}

// LIGHTLOC_KERNELS=gpu (ctest runs this file a second time with it, ops.gemm.tiled_env) selects
// the tiled family for every gemm() call that does not choose: a product with an idle device
// then runs split into slices plus the reduce.
TEST_F(GemmTiledTest, EnvironmentSelectsTheFamily) {
  auto& ctx = context();
  const auto env = rt::getEnv("LIGHTLOC_KERNELS");
  const bool cpu = ctx.description().vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU;
  const bool want_tiled = env && *env == "gpu" ? true : env && *env == "cpu" ? false : !cpu;
  EXPECT_EQ(rt::resolveKernelFamily(ctx, rt::KernelFamily::Auto),
            want_tiled ? rt::KernelFamily::Tiled : rt::KernelFamily::Subgroup);
  Tensor a(ctx, "A", 16, 4096), b(ctx, "B", 4096, 16), c(ctx, "C", 16, 16);
  rt::Stream s(ctx);
  gemm(s, Transpose::NN, a, b, c);
  EXPECT_EQ(s.pendingDispatches(), want_tiled && rt::kernelProfile(ctx).split_target_groups > 1 ? 2u : 1u);
  s.submitAndWait();
}

}  // namespace
}  // namespace lightloc::ops
