// Regression-head benchmark: one fused training step (forward, L1 loss, backward, clipping, AdamW;
// one submit) and the inference forward on 65,536 rows at C = 537, H = 1074, reported as rows/s
// and GFLOP/s (counted from the layer shapes), with the dispatch count of the step; then the same
// step in PyTorch on the CPU (tools/heads_torch.py, run as a child process) and the ratio.
#include "tools/bench/heads_bench.h"

#include "lightloc/model/regressor_head.h"
#include "lightloc/train/scr_step.h"
#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/stream.h"
#include "tools/bench/bench_util.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>
#include <vector>

#include <unistd.h>

namespace lightloc::bench {

namespace {

struct DeviceFigures {
  double train_seconds = 0.0, infer_seconds = 0.0, loss = 0.0;
  size_t dispatches = 0;
  uint64_t submits_per_step = 0;
  std::string device;
};

DeviceFigures runDevice(const HeadsBenchOptions& o, double* train_flops, double* infer_flops) {
  auto ctx = rt::Context::create();
  model::RegressorHead head(*ctx, model::RegressorHeadConfig::fromClasses(o.classes));
  const uint64_t c = head.config().channels;
  *train_flops = head.trainingFlops(o.rows);
  *infer_flops = 2.0 * double(o.rows) * double(head.macsPerRow());

  std::mt19937_64 rng(1);
  std::uniform_real_distribution<float> uniform(-1.0f, 1.0f);
  std::vector<float> hx(o.rows * c), ht(o.rows * 3);
  for (float& v : hx) v = uniform(rng);
  for (float& v : ht) v = uniform(rng);
  ops::Tensor x = ops::Tensor::fromHost(*ctx, "x", o.rows, c, hx);
  ops::Tensor target = ops::Tensor::fromHost(*ctx, "target", o.rows, 3, ht);

  train::ScrStepConfig config;
  config.schedule.total_steps = static_cast<uint64_t>(o.steps) + 1;
  train::ScrTrainStep step(*ctx, head, config);
  rt::Stream stream(*ctx);
  DeviceFigures f;
  f.device = deviceSummary(*ctx);
  std::vector<double> samples;
  for (int i = 0; i <= o.steps; ++i) {  // step 0 is the warm-up (pipelines, first-touch allocation)
    const uint64_t submits = stream.totalSubmits();
    const double t0 = now();
    const train::ScrStepResult r = step.run(stream, x, target);
    if (i > 0) samples.push_back(now() - t0);
    f.dispatches = r.dispatches;
    f.submits_per_step = stream.totalSubmits() - submits;
    f.loss = r.loss;
  }
  std::sort(samples.begin(), samples.end());
  f.train_seconds = samples[samples.size() / 2];
  f.infer_seconds = timeMedian(
      [&] {
        head.forward(stream, x, {});
        stream.submitAndWait();
      },
      0.0, o.steps);
  return f;
}

// The peer script: the option, else tools/heads_torch.py above the executable's build folder or
// below the working directory.
std::filesystem::path findTorchScript(const std::string& option) {
  if (!option.empty()) return option;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  std::vector<std::filesystem::path> candidates{"tools/heads_torch.py"};
  if (!ec) candidates.push_back(exe.parent_path().parent_path().parent_path() / "tools/heads_torch.py");
  for (const auto& p : candidates) {
    if (std::filesystem::exists(p)) return p;
  }
  return {};
}

}  // namespace

int runHeadsBench(const HeadsBenchOptions& o) {
  if (o.rows < 2 || o.steps < 1) {
    std::fprintf(stderr, "lightloc-bench heads: --rows must be >= 2 and --steps >= 1\n");
    return 1;
  }
  double train_flops = 0.0, infer_flops = 0.0;
  const DeviceFigures d = runDevice(o, &train_flops, &infer_flops);
  std::printf("device: %s\n", d.device.c_str());
  std::printf("regression head, %llu rows, k = %llu (C = %llu, H = %llu), median of %d steps after a warm-up\n",
              static_cast<unsigned long long>(o.rows), static_cast<unsigned long long>(o.classes),
              static_cast<unsigned long long>(512 + o.classes), static_cast<unsigned long long>(2 * (512 + o.classes)),
              o.steps);
  std::printf("training step: %.1f GFLOP counted from the layer shapes, %zu dispatches, %llu submit(s) per step\n",
              train_flops / 1e9, d.dispatches, static_cast<unsigned long long>(d.submits_per_step));
  std::printf("%-22s %12s %12s %12s\n", "", "s/step", "rows/s", "GFLOP/s");
  std::printf("%-22s %12.3f %12.0f %12.1f\n", "LightLoc-VK train", d.train_seconds, o.rows / d.train_seconds,
              train_flops / d.train_seconds / 1e9);
  std::printf("%-22s %12.3f %12.0f %12.1f\n", "LightLoc-VK inference", d.infer_seconds, o.rows / d.infer_seconds,
              infer_flops / d.infer_seconds / 1e9);
  if (!std::isfinite(d.loss)) {
    std::fprintf(stderr, "lightloc-bench heads: the training loss is not finite (%g)\n", d.loss);
    return 1;
  }
  std::fflush(stdout);  // the peer runs for minutes: show the device figures first
  if (!o.peer) return 0;

  const auto script = findTorchScript(o.torch_script);
  if (script.empty() || std::system("/usr/bin/python3 -c 'import torch' >/dev/null 2>&1") != 0) {
    std::printf("PyTorch peer missing (%s): no side-by-side figure\n",
                script.empty() ? "tools/heads_torch.py not found" : "/usr/bin/python3 cannot import torch");
    return 0;
  }
  const auto out =
      std::filesystem::temp_directory_path() / ("lightloc_heads_torch_" + std::to_string(::getpid()) + ".json");
  const std::string command =
      "env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE GLIBC_TUNABLES=glibc.malloc.hugetlb=1 "
      "/usr/bin/python3 '" +
      script.string() + "' --rows " + std::to_string(o.rows) + " --classes " + std::to_string(o.classes) + " --steps " +
      std::to_string(o.steps) +
      // torch here defaults to 1 thread: give it every core lavapipe uses
      " --threads " + std::to_string(std::max(1u, std::thread::hardware_concurrency())) + " > '" + out.string() + "'";
  const int rc = std::system(command.c_str());
  nlohmann::json peer;
  std::ifstream in(out);
  if (rc != 0 || !(in >> peer)) {
    std::printf("PyTorch peer failed (exit %d): no side-by-side figure\n", rc);
    std::filesystem::remove(out);
    return 0;
  }
  std::filesystem::remove(out);
  const double pt = peer.at("train_seconds"), pi = peer.at("infer_seconds");
  std::printf("%-22s %12.3f %12.0f %12.1f   (torch %s, %d threads)\n", "PyTorch CPU train", pt, o.rows / pt,
              train_flops / pt / 1e9, peer.at("torch").get<std::string>().c_str(), peer.at("threads").get<int>());
  std::printf("%-22s %12.3f %12.0f %12.1f\n", "PyTorch CPU inference", pi, o.rows / pi, infer_flops / pi / 1e9);
  std::printf("ratio LightLoc-VK / PyTorch (rows/s): train %.2fx, inference %.2fx\n", pt / d.train_seconds,
              pi / d.infer_seconds);
  return 0;
}

}  // namespace lightloc::bench
