// Sparse convolution benchmark: a LiDAR frame (a KITTI .bin scan, or a synthetic street scanned by
// a 64-beam sensor) voxelized at 0.25 m, then each layer of LightLoc's encoder (and 32->32, 64->64
// stride-1 convs) timed on the Vulkan device, forward and backward. Every layer's output is spot-
// checked against a double-precision sum over its kernel map, so a fast wrong kernel cannot report
// a figure. The kernel maps are exported for tools/sparse_conv_torch.py, which runs the same
// layers on the same coordinates with PyTorch on the CPU. Both convolution kernel families run
// side by side (--kernels), with the speed-up of the tiled one (t/sg: subgroup ms / tiled ms).
#include "tools/bench/sparse_conv_bench.h"

#include "base/atomic_file.h"
#include "base/error.h"
#include "ops/sparse/coordinate_manager.h"
#include "ops/sparse/sparse_conv.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/encoder_pass.h"
#include "tools/bench/synthetic_scan.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>

namespace lightloc::bench {

namespace {

using ops::Tensor;
using namespace ops::sparse;

struct Layer {
  const char* name;
  uint32_t cin, cout;
  int32_t kernel, stride, in_stride;  // in_stride: tensor stride of the input map
  bool relu;
};

// LightLoc's encoder (reference 1.2) and the two stride-1 reference convs of lavapipe-perf.md 6.
const Layer kLayers[] = {
    {"conv1", 3, 32, 3, 1, 1, true},         {"conv2", 32, 64, 3, 2, 1, true},
    {"conv3", 64, 128, 3, 2, 2, true},       {"conv4", 128, 256, 3, 2, 4, true},
    {"res1_conv1", 256, 256, 3, 1, 8, true}, {"res1_conv2", 256, 256, 1, 1, 8, true},
    {"res1_conv3", 256, 256, 3, 1, 8, true}, {"res2_conv1", 256, 512, 3, 1, 8, true},
    {"res2_conv2", 512, 512, 1, 1, 8, true}, {"res2_conv3", 512, 512, 3, 1, 8, true},
    {"res2_skip", 256, 512, 1, 1, 8, false}, {"s1_32to32", 32, 32, 3, 1, 1, false},
    {"s1_64to64", 64, 64, 3, 1, 1, false},
};

struct Measured {
  std::vector<int32_t> nbr;  // n_out x volume (identity for 1x1 stride-1 layers)
  uint64_t n_in = 0, n_out = 0, pairs = 0;
  double fwd_ms = 0, bwd_ms = 0, wgrad_ms = 0, check = 0;
};

// Largest relative error of 32 sampled output rows against a double-precision map sum.
double spotCheck(const Layer& l, const Measured& m, const std::vector<float>& x, const std::vector<float>& w,
                 const std::vector<float>& b, const std::vector<float>& y) {
  const uint32_t volume = uint32_t(l.kernel * l.kernel * l.kernel);
  std::mt19937_64 rng(5);
  double worst = 0.0;
  for (int s = 0; s < 32 && m.n_out > 0; ++s) {
    const uint64_t o = rng() % m.n_out, j = rng() % l.cout;
    double acc = b[j], mag = std::abs(b[j]);
    for (uint32_t k = 0; k < volume; ++k) {
      const int32_t i = m.nbr[o * volume + k];
      if (i < 0) continue;
      for (uint32_t c = 0; c < l.cin; ++c) {
        const double t = double(x[uint64_t(i) * l.cin + c]) * w[(uint64_t(k) * l.cin + c) * l.cout + j];
        acc += t;
        mag += std::abs(t);
      }
    }
    if (l.relu) acc = std::max(acc, 0.0);
    worst = std::max(worst, std::abs(acc - y[o * l.cout + j]) / (mag + 1e-30));
  }
  return worst;
}

void writeExport(const std::string& path, const std::vector<Measured>& measured) {
  std::string bytes;
  auto put = [&](const void* p, size_t n) { bytes.append(static_cast<const char*>(p), n); };
  const uint32_t version = 1, count = uint32_t(measured.size());
  put("LLSPARSE", 8);
  put(&version, 4);
  put(&count, 4);
  for (size_t i = 0; i < measured.size(); ++i) {
    const Layer& l = kLayers[i];
    const Measured& m = measured[i];
    char name[24] = {};
    std::snprintf(name, sizeof(name), "%s", l.name);
    const uint32_t head[6] = {
        uint32_t(m.n_in), uint32_t(m.n_out), l.cin, l.cout, uint32_t(l.kernel * l.kernel * l.kernel), l.relu ? 1u : 0u};
    put(name, sizeof(name));
    put(head, sizeof(head));
    put(&m.fwd_ms, 8);
    put(&m.bwd_ms, 8);
    put(m.nbr.data(), m.nbr.size() * 4);
  }
  writeFileAtomically(path, bytes);
}

}  // namespace

int runSparseConvBench(const SparseBenchOptions& options) {
  auto ctx = rt::Context::create();
  const std::vector<float> points = options.scan.empty() ? syntheticFrame() : readKittiXyz(options.scan);
  const uint64_t n_points = points.size() / 3;
  CoordinateManager manager(*ctx);
  rt::Stream stream(*ctx);
  Tensor pts = Tensor::fromHost(*ctx, "points", n_points, 3, points);
  const std::vector<uint64_t> frames{n_points};
  Voxelization vox = manager.voxelize(stream, pts, frames, options.voxel_size);  // warm-up (pipelines)
  const double vox_ms = 1e3 * timeMedian(
                                  [&] {
                                    CoordinateManager m(*ctx);
                                    Voxelization v = m.voxelize(stream, pts, frames, options.voxel_size);
                                  },
                                  options.min_seconds);
  std::printf("device: %s\nframe: %s, %llu points, %llu voxels at %.2f m (voxelization %.2f ms)\n",
              deviceSummary(*ctx).c_str(), options.scan.empty() ? "synthetic street" : options.scan.c_str(),
              (unsigned long long)n_points, (unsigned long long)vox.map->rows(), options.voxel_size, vox_ms);

  // Every map the encoder's layers need: built on demand (one submit or more per map, as the layers
  // ask) and by CoordinateManager::prepare (two submits), side by side.
  MapPlan plan;
  for (const Layer& l : kLayers) {
    if (l.kernel > 1 || l.stride > 1) plan.kernel_maps.push_back({l.in_stride, l.kernel, l.stride});
  }
  plan.tensor_strides.push_back(8);
  auto buildOnDemand = [&] {
    CoordinateManager m(*ctx);
    Voxelization v = m.voxelize(stream, pts, frames, options.voxel_size);
    std::map<int32_t, std::shared_ptr<const CoordinateMap>> by_stride{{1, v.map}};
    for (int32_t s = 2; s <= 8; s *= 2) by_stride[s] = m.strided(stream, by_stride[s / 2], 2);
    for (const KernelMapKey& k : plan.kernel_maps)
      m.kernelMap(stream, by_stride.at(k.tensor_stride), k.kernel_size, k.stride);
    m.strided(stream, v.map, 8);
    stream.submitAndWait();
  };
  auto buildPrepared = [&] {
    CoordinateManager m(*ctx);
    m.prepare(stream, pts, frames, options.voxel_size, plan);
    stream.submitAndWait();
  };
  auto submitsOf = [&](const std::function<void()>& f) {
    const uint64_t before = ctx->submits();
    f();
    return ctx->submits() - before;
  };
  const uint64_t on_demand_submits = submitsOf(buildOnDemand), prepared_submits = submitsOf(buildPrepared);
  const double on_demand_ms = 1e3 * timeMedian(buildOnDemand, options.min_seconds);
  const double prepared_ms = 1e3 * timeMedian(buildPrepared, options.min_seconds);
  std::printf("encoder maps: on demand %.2f ms (%llu submits), prepared %.2f ms (%llu submits), ratio %.2fx\n",
              on_demand_ms, (unsigned long long)on_demand_submits, prepared_ms, (unsigned long long)prepared_submits,
              on_demand_ms / prepared_ms);
  if (options.maps_only) return 0;

  std::map<int32_t, std::shared_ptr<const CoordinateMap>> maps{{1, vox.map}};
  for (int32_t s = 2; s <= 8; s *= 2) maps[s] = manager.strided(stream, maps[s / 2], 2);
  const std::vector<rt::KernelFamily> families = benchFamilies(options.kernels);
  const rt::KernelProfile profile = rt::kernelProfile(*ctx);
  std::printf("kernels: default %s; tiled tile %u rows x %u channels (%u rows per thread), table row '%s'\n",
              rt::kernelFamilyName(profile.family), profile.sparse.rows, 4 * profile.sparse.cols4,
              profile.sparse.rows_per_thread, profile.name.c_str());
  std::printf("%-11s %9s %3s %7s %7s %9s | %9s %8s %9s | %9s %8s %9s | %8s %8s\n", "layer", "channels", "s", "rows_in",
              "rows_out", "pairs", "sg fwd_ms", "GFLOP/s", "bwd_ms", "tl fwd_ms", "GFLOP/s", "bwd_ms", "fwd t/sg",
              "bwd t/sg");
  if (options.backward) {
    std::printf(
        "under each layer: its weight gradient alone (wgrad_ms) and its backward over the default family's "
        "forward (bwd/fwd)\n");
  }
  std::vector<Measured> measured;
  bool ok = true;
  std::mt19937_64 rng(1);
  for (const Layer& l : kLayers) {
    const SparseConvSpec spec{l.cin, l.cout, l.kernel, l.stride};
    SparseTensor in{maps.at(l.in_stride), {}};
    std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
    std::vector<float> x(in.rows() * l.cin), w(uint64_t(spec.volume()) * l.cin * l.cout), b(l.cout);
    for (auto& v : x) v = dist(rng);
    for (auto& v : w) v = dist(rng) / std::sqrt(float(spec.volume() * l.cin));
    for (auto& v : b) v = dist(rng);
    in.features = Tensor::fromHost(*ctx, "x", in.rows(), l.cin, x);
    Tensor weights = Tensor::fromHost(*ctx, "W", w.size() / l.cout, l.cout, w);
    Tensor bias = Tensor::fromHost(*ctx, "b", 1, l.cout, b);

    Measured m;
    m.n_in = in.rows();
    SparseTensor out = sparseConvForward(stream, manager, in, spec, weights, &bias, l.relu);
    stream.submitAndWait();
    m.n_out = out.rows();
    if (l.kernel == 1 && l.stride == 1) {
      m.nbr.resize(m.n_out);
      for (uint64_t i = 0; i < m.n_out; ++i) m.nbr[i] = int32_t(i);
    } else {
      m.nbr = manager.kernelMap(stream, in.map, l.kernel, l.stride).nbr.downloadInts();
    }
    m.pairs = uint64_t(std::count_if(m.nbr.begin(), m.nbr.end(), [](int32_t v) { return v >= 0; }));
    const double flops = 2.0 * double(m.pairs) * l.cin * l.cout;
    Tensor grad_out = Tensor::fromHost(*ctx, "dY", out.rows(), l.cout, out.features.download());
    double fwd[2] = {0, 0}, bwd[2] = {0, 0};  // subgroup, tiled (ms; 0 = not run)
    for (rt::KernelFamily f : families) {
      SparseConvOptions o;
      o.kernel = f;
      o.algorithm = options.algorithm;
      const int i = f == rt::KernelFamily::Tiled ? 1 : 0;
      // Results stay alive until the submit has run: their buffers are bound by the recorded work.
      SparseTensor y = sparseConvForward(stream, manager, in, spec, weights, &bias, l.relu, o);
      stream.submitAndWait();
      m.check = std::max(m.check, spotCheck(l, m, x, w, b, y.features.download()));
      fwd[i] = 1e3 * timeMedian(
                         [&] {
                           SparseTensor t = sparseConvForward(stream, manager, in, spec, weights, &bias, l.relu, o);
                           stream.submitAndWait();
                         },
                         options.min_seconds);
      if (options.backward) {
        bwd[i] = 1e3 * timeMedian(
                           [&] {
                             SparseConvGradients g =
                                 sparseConvBackward(stream, manager, in, spec, weights, grad_out, o);
                             stream.submitAndWait();
                           },
                           options.min_seconds);
      }
    }
    const int def = profile.family == rt::KernelFamily::Tiled && fwd[1] > 0 ? 1 : fwd[0] > 0 ? 0 : 1;
    m.fwd_ms = fwd[def];
    m.bwd_ms = bwd[def];
    if (options.backward) {
      // The weight gradient alone (one kernel for both families); 1x1 layers run the GEMM's TN form.
      Tensor gw(*ctx, "dW", weights.rows(), l.cout);
      SparseConvOptions o;
      o.algorithm = options.algorithm;
      m.wgrad_ms = 1e3 * timeMedian(
                             [&] {
                               sparseConvWeightGradient(stream, manager, in, spec, grad_out, gw, o);
                               stream.submitAndWait();
                             },
                             options.min_seconds);
    }
    const bool good = m.check < 1e-4;
    ok = ok && good;
    auto rate = [&](double ms, double f) { return ms > 0 ? f / (ms * 1e6) : 0.0; };
    auto ratio = [](double tiled_ms, double sg_ms) { return tiled_ms > 0 && sg_ms > 0 ? sg_ms / tiled_ms : 0.0; };
    std::printf("%-11s %4u->%-4u %3d %7llu %7llu %9llu | %9s %8s %9s | %9s %8s %9s | %8s %8s%s\n", l.name, l.cin,
                l.cout, l.stride, (unsigned long long)m.n_in, (unsigned long long)m.n_out, (unsigned long long)m.pairs,
                cell(fwd[0], "%.2f").c_str(), cell(rate(fwd[0], flops), "%.1f").c_str(), cell(bwd[0], "%.2f").c_str(),
                cell(fwd[1], "%.2f").c_str(), cell(rate(fwd[1], flops), "%.1f").c_str(), cell(bwd[1], "%.2f").c_str(),
                cell(ratio(fwd[1], fwd[0]), "%.2f").c_str(), cell(ratio(bwd[1], bwd[0]), "%.2f").c_str(),
                good ? "" : "  CHECK FAILED");
    if (options.backward) {
      std::printf("%-11s wgrad_ms %.2f (%.1f GFLOP/s), bwd/fwd %.2f\n", "", m.wgrad_ms, rate(m.wgrad_ms, flops),
                  m.fwd_ms > 0 ? m.bwd_ms / m.fwd_ms : 0.0);
    }
    std::fflush(stdout);
    measured.push_back(std::move(m));
  }
  if (options.backward) printEncoderPass(*ctx, manager, stream, vox.map, options.min_seconds);
  if (!options.export_path.empty()) {
    writeExport(options.export_path, measured);
    std::printf("kernel maps written to %s (run tools/sparse_conv_torch.py %s)\n", options.export_path.c_str(),
                options.export_path.c_str());
  }
  return ok ? 0 : 1;
}

}  // namespace lightloc::bench
