// GEMM benchmark: the shapes LightLoc trains with, on the Vulkan device with both kernel families
// (subgroup and tiled, side by side with their ratio), next to Eigen's GEMM on the host CPU in the
// same process. Every device result is spot-checked against a
// double-precision dot product, so a fast wrong kernel cannot report a figure.
#include "tools/bench/gemm_bench.h"

#include "ops/gemm.h"
#include "ops/gemm_tiled.h"
#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "tools/bench/bench_util.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

namespace lightloc::bench {

namespace {

struct Shape {
  ops::Transpose t;
  uint64_t m, n, k;
  const char* role;
};

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Max relative error of 64 sampled outputs against double-precision dot products.
double spotCheck(const Shape& s, const RowMatrix& a, const RowMatrix& b, const std::vector<float>& c) {
  std::mt19937_64 rng(7);
  double worst = 0.0;
  for (int i = 0; i < 64; ++i) {
    const uint64_t r = rng() % s.m, col = rng() % s.n;
    double acc = 0.0, mag = 0.0;
    for (uint64_t p = 0; p < s.k; ++p) {
      const double av = s.t == ops::Transpose::TN ? a(p, r) : a(r, p);
      const double bv = s.t == ops::Transpose::NT ? b(col, p) : b(p, col);
      acc += av * bv;
      mag += std::abs(av * bv);
    }
    worst = std::max(worst, std::abs(acc - c[r * s.n + col]) / (mag + 1e-30));
  }
  return worst;
}

}  // namespace

// Interleaved rounds over the tile configurations of one shape per transpose, so that a loaded
// machine affects every configuration alike; prints the median GFLOP/s of each.
static int runSweep(rt::Context& ctx, double min_seconds, const std::vector<uint64_t>& shape) {
  const uint32_t sg = ctx.limits().subgroup_size;
  struct Config {
    ops::Transpose t;
    ops::GemmTiles tiles;
    std::vector<double> gflops;
  };
  std::vector<Config> configs;
  for (uint32_t tm : {8u, 16u, 24u, 32u}) {
    configs.push_back({ops::Transpose::NT, {sg, tm}, {}});
    configs.push_back({ops::Transpose::NN, {sg, tm}, {}});
  }
  std::vector<uint64_t> tn_chunks;
  configs.push_back({ops::Transpose::TN, {sg, 0}, {}});  // rows 0: transpose + NN with tuned tiles
  tn_chunks.push_back(0);
  for (uint32_t tm : {8u, 16u}) {
    if (sg % (tm / 4) != 0) continue;
    for (uint64_t chunk : {1024ull, 2048ull, 8192ull, 1ull << 40}) {
      configs.push_back({ops::Transpose::TN, {sg, tm}, {}});
      tn_chunks.push_back(chunk);
    }
  }
  const uint64_t m = shape.at(0), n = shape.at(1), k = shape.at(2);
  RowMatrix a = RowMatrix::Random(m, k), b = RowMatrix::Random(k, n);
  ops::Tensor ta = ops::Tensor::fromHost(ctx, "A", m, k, {a.data(), size_t(a.size())});
  ops::Tensor tb = ops::Tensor::fromHost(ctx, "B", k, n, {b.data(), size_t(b.size())});
  RowMatrix bt = b.transpose();
  ops::Tensor tbt = ops::Tensor::fromHost(ctx, "Bt", n, k, {bt.data(), size_t(bt.size())});
  ops::Tensor tc(ctx, "C", m, n), tw(ctx, "W", k, n);
  rt::Stream stream(ctx);
  for (int round = 0; round < 3; ++round) {
    size_t tn_index = 0;
    for (auto& c : configs) {
      ops::GemmOptions o;
      o.tiles = c.tiles;
      o.nt_path = ops::GemmPath::Direct;  // the NT kernel's own tiles; NN rows show the transposed path
      if (c.t == ops::Transpose::TN) {
        o.tn_k_chunk = tn_chunks[tn_index++];
        o.tn_path = c.tiles.rows == 0 ? ops::TnPath::Transpose : ops::TnPath::Direct;
        if (c.tiles.rows == 0) o.tiles = {0, 0};
      }
      const double t = timeMedian(
          [&] {
            if (c.t == ops::Transpose::TN)
              ops::gemm(stream, c.t, ta, tc, tw, {}, o);  // K x N over the M rows
            else
              ops::gemm(stream, c.t, ta, c.t == ops::Transpose::NT ? tbt : tb, tc, {}, o);
            stream.submitAndWait();
          },
          min_seconds / 3, 1);
      c.gflops.push_back(ops::gemmFlops(m, n, k) / t * 1e-9);
    }
  }
  std::printf("\n%-4s %-8s %-8s %-10s %12s   (%llux%llux%llu, TN %llux%llux%llu, median of 3 interleaved rounds)\n",
              "form", "lanes", "rows", "K chunk", "GFLOP/s", static_cast<unsigned long long>(m),
              static_cast<unsigned long long>(n), static_cast<unsigned long long>(k),
              static_cast<unsigned long long>(k), static_cast<unsigned long long>(n),
              static_cast<unsigned long long>(m));
  size_t tn_index = 0;
  for (auto& c : configs) {
    std::sort(c.gflops.begin(), c.gflops.end());
    std::string chunk = "-";
    if (c.t == ops::Transpose::TN) {
      const uint64_t v = tn_chunks[tn_index++];
      chunk = v >= (1ull << 40) ? "none" : v == 0 ? "via NN" : std::to_string(v);
    }
    std::printf("%-4s %-8u %-8u %-10s %12.1f\n", ops::transposeName(c.t), c.tiles.subgroup, c.tiles.rows, chunk.c_str(),
                c.gflops[1]);
  }
  return 0;
}

// The tiled family's tiles and split-K in interleaved rounds: the forward and input-gradient
// reference shapes and the head's widest weight gradient (1074 x 1074 x 65,536), for tuning the
// tile table on a GPU. Prints the median GFLOP/s of each configuration.
static int runTiledSweep(rt::Context& ctx, double min_seconds) {
  struct Config {
    ops::Transpose t;
    rt::GemmTile tile;
    uint32_t split;  // 0: the device's choice
    std::vector<double> gflops;
  };
  const rt::GemmTile tiles[] = {{128, 128, 8, 8, 8}, {128, 128, 16, 8, 8}, {128, 64, 8, 8, 4}, {64, 128, 8, 4, 8},
                                {64, 64, 8, 4, 4},   {64, 64, 16, 8, 8},   {32, 32, 8, 4, 4}};
  std::vector<Config> configs;
  for (const rt::GemmTile& tile : tiles) {
    if (tile.threads() > ctx.limits().max_workgroup_invocations || tile.sharedBytes() > ctx.limits().max_shared_memory)
      continue;
    for (ops::Transpose t : {ops::Transpose::NT, ops::Transpose::NN}) configs.push_back({t, tile, 0, {}});
    for (uint32_t split : {0u, 1u, 4u, 8u, 16u}) configs.push_back({ops::Transpose::TN, tile, split, {}});
  }
  const uint64_t m = 16384, n = 512, k = 512, wm = 1074, wk = 65536;
  RowMatrix a = RowMatrix::Random(m, k), b = RowMatrix::Random(k, n), g = RowMatrix::Random(wk, wm);
  ops::Tensor ta = ops::Tensor::fromHost(ctx, "A", m, k, {a.data(), size_t(a.size())});
  ops::Tensor tb = ops::Tensor::fromHost(ctx, "B", k, n, {b.data(), size_t(b.size())});
  ops::Tensor tg = ops::Tensor::fromHost(ctx, "dY", wk, wm, {g.data(), size_t(g.size())});
  ops::Tensor tc(ctx, "C", m, n), tw(ctx, "dW", wm, wm);
  rt::Stream stream(ctx);
  for (int round = 0; round < 3; ++round) {
    for (auto& c : configs) {
      ops::GemmOptions o;
      o.kernel = rt::KernelFamily::Tiled;
      o.tile = c.tile;
      o.split_k = c.split;
      const bool tn = c.t == ops::Transpose::TN;  // dW = dY^T dY over the 65,536 rows
      const ops::Tensor &x = tn ? tg : ta, &y = tn ? tg : tb;
      ops::Tensor& z = tn ? tw : tc;
      auto run = [&] {
        ops::gemm(stream, c.t, x, y, z, {}, o);
        stream.submitAndWait();
      };
      const double t = timeMedian(run, min_seconds / 3, 1);
      c.gflops.push_back((c.t == ops::Transpose::TN ? ops::gemmFlops(wm, wm, wk) : ops::gemmFlops(m, n, k)) / t * 1e-9);
    }
  }
  const rt::KernelProfile profile = rt::kernelProfile(ctx);
  std::printf("\n%-4s %-24s %-7s %-16s %10s   (NT/NN 16384x512x512, TN 1074x1074x65536; median of 3 rounds)\n", "form",
              "tile BMxBNxBK (TMxTN)", "threads", "slices", "GFLOP/s");
  for (auto& c : configs) {
    std::sort(c.gflops.begin(), c.gflops.end());
    const uint64_t gm = c.t == ops::Transpose::TN ? wm : m, gn = c.t == ops::Transpose::TN ? wm : n;
    const uint64_t gk = c.t == ops::Transpose::TN ? wk : k;
    const uint32_t used = ops::gemmSplitK(profile, c.tile, gm, gn, gk, c.split);
    const std::string tile = std::to_string(c.tile.bm) + "x" + std::to_string(c.tile.bn) + "x" +
                             std::to_string(c.tile.bk) + " (" + std::to_string(c.tile.tm) + "x" +
                             std::to_string(c.tile.tn) + ")";
    const std::string slices = std::to_string(used) + (c.split ? "" : " (auto)");
    std::printf("%-4s %-24s %-7u %-16s %10.1f\n", ops::transposeName(c.t), tile.c_str(), c.tile.threads(),
                slices.c_str(), c.gflops[1]);
  }
  return 0;
}

int runGemmBench(const GemmBenchOptions& options) {
  auto ctx = rt::Context::create();
  if (options.sweep) {
    // Each family's own sweep; the tiled one only where asked for on CPU devices (it is slow there).
    const std::vector<rt::KernelFamily> families = benchFamilies(options.kernels);
    const bool cpu = ctx->description().vk_type == VK_PHYSICAL_DEVICE_TYPE_CPU;
    int rc = 0;
    for (rt::KernelFamily f : families) {
      if (f == rt::KernelFamily::Subgroup) rc |= runSweep(*ctx, options.min_seconds, options.sweep_shape);
      if (f == rt::KernelFamily::Tiled && (!cpu || families.size() == 1))
        rc |= runTiledSweep(*ctx, options.min_seconds);
    }
    return rc;
  }
  std::printf("device: %s\n", deviceSummary(*ctx).c_str());
  std::printf("peer:   Eigen %d.%d.%d GEMM on the host CPU, %d threads\n", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
              EIGEN_MINOR_VERSION, Eigen::nbThreads());
  std::vector<Shape> shapes = {
      {ops::Transpose::NT, 16384, 512, 512, "reference shape (forward)"},
      {ops::Transpose::NN, 16384, 512, 512, "reference shape (input grad)"},
      {ops::Transpose::TN, 512, 512, 16384, "reference shape (weight grad)"},
      {ops::Transpose::NT, 65536, 537, 537, "head C->C forward"},
      {ops::Transpose::NT, 65536, 1074, 537, "head C->H forward"},
      {ops::Transpose::NT, 65536, 537, 1074, "head H->C forward"},
      {ops::Transpose::NN, 65536, 537, 1074, "head C->H input grad"},
      {ops::Transpose::TN, 537, 537, 65536, "head C->C weight grad"},
      {ops::Transpose::TN, 1074, 537, 65536, "head C->H weight grad"},
      {ops::Transpose::TN, 537, 1074, 65536, "head H->C weight grad"},
  };
  if (options.quick) shapes.resize(3);
  const std::vector<rt::KernelFamily> families = benchFamilies(options.kernels);
  const rt::KernelProfile profile = rt::kernelProfile(*ctx);
  std::printf("kernels: default %s; tiled tile %ux%ux%u (%ux%u per thread, %u threads), table row '%s'\n",
              rt::kernelFamilyName(profile.family), profile.gemm.bm, profile.gemm.bn, profile.gemm.bk, profile.gemm.tm,
              profile.gemm.tn, profile.gemm.threads(), profile.name.c_str());
  std::printf("\n%-4s %-22s %-30s %10s %10s %8s %6s %10s %8s %10s\n", "form", "M x N x K", "role", "subgroup", "tiled",
              "tiled/sg", "slices", "Eigen", "best/Eig", "max rel err");
  std::printf("%-4s %-22s %-30s %10s %10s %8s %6s %10s %8s %10s\n", "", "", "", "GFLOP/s", "GFLOP/s", "", "", "GFLOP/s",
              "", "");
  bool all_ok = true;
  for (const auto& s : shapes) {
    const uint64_t ar = s.t == ops::Transpose::TN ? s.k : s.m, ac = s.t == ops::Transpose::TN ? s.m : s.k;
    const uint64_t br = s.t == ops::Transpose::NT ? s.n : s.k, bc = s.t == ops::Transpose::NT ? s.k : s.n;
    RowMatrix a = RowMatrix::Random(ar, ac), b = RowMatrix::Random(br, bc);
    ops::Tensor ta = ops::Tensor::fromHost(*ctx, "A", ar, ac, {a.data(), size_t(a.size())});
    ops::Tensor tb = ops::Tensor::fromHost(*ctx, "B", br, bc, {b.data(), size_t(b.size())});
    ops::Tensor tc(*ctx, "C", s.m, s.n);
    rt::Stream stream(*ctx);
    const double flops = ops::gemmFlops(s.m, s.n, s.k);
    double g_family[2] = {0.0, 0.0};  // subgroup, tiled; 0 = not run
    double err = 0.0;
    for (rt::KernelFamily f : families) {
      ops::GemmOptions o;
      o.kernel = f;
      const double t = timeMedian(
          [&] {
            ops::gemm(stream, s.t, ta, tb, tc, {}, o);
            stream.submitAndWait();
          },
          options.min_seconds);
      err = std::max(err, spotCheck(s, a, b, tc.download()));
      g_family[f == rt::KernelFamily::Tiled ? 1 : 0] = flops / t * 1e-9;
    }
    RowMatrix c(s.m, s.n);
    const double t_cpu = timeMedian(
        [&] {
          if (s.t == ops::Transpose::NN)
            c.noalias() = a * b;
          else if (s.t == ops::Transpose::NT)
            c.noalias() = a * b.transpose();
          else
            c.noalias() = a.transpose() * b;
        },
        options.min_seconds);
    const double g_cpu = flops / t_cpu * 1e-9;
    const std::string dims = std::to_string(s.m) + "x" + std::to_string(s.n) + "x" + std::to_string(s.k);
    const std::string ratio = g_family[0] > 0 && g_family[1] > 0 ? cell(g_family[1] / g_family[0], "%.2f") : "-";
    const uint32_t slices = ops::gemmSplitK(profile, profile.gemm, s.m, s.n, s.k);
    std::printf("%-4s %-22s %-30s %10s %10s %8s %6u %10.1f %8.2f %10.1e%s\n", ops::transposeName(s.t), dims.c_str(),
                s.role, cell(g_family[0], "%.1f").c_str(), cell(g_family[1], "%.1f").c_str(), ratio.c_str(), slices,
                g_cpu, std::max(g_family[0], g_family[1]) / g_cpu, err, err > 1e-4 ? "  WRONG" : "");
    std::fflush(stdout);
    if (err > 1e-4) all_ok = false;
  }
  return all_ok ? 0 : 1;
}

}  // namespace lightloc::bench
