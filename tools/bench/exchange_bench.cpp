// Timing of the staging, allreduce and ordered chain of the gradient exchange.
#include "tools/bench/exchange_bench.h"

#include "lightloc/model/encoder.h"
#include "lightloc/model/regressor_head.h"
#include "lightloc/parallel/communicator.h"
#include "lightloc/parallel/ordered_sum.h"
#include "lightloc/parallel/rank_device.h"
#include "lightloc/train/gradient_staging.h"
#include "ops/nn/module.h"
#include "runtime/context.h"
#include "runtime/device_info.h"
#include "tools/bench/bench_util.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

namespace lightloc::bench {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// The median of `rounds` timings of f (ms), every rank starting together.
template <typename F>
double medianMs(parallel::Communicator& comm, uint32_t rounds, F&& f) {
  std::vector<double> ms;
  for (uint32_t r = 0; r <= rounds; ++r) {
    comm.barrier();  // the exchange alone, not the wait for a slower rank
    const auto t = Clock::now();
    f();
    if (r > 0) ms.push_back(msSince(t));  // round 0 warms up
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int runExchangeBench(const ExchangeBenchOptions& options) {
  parallel::Communicator& comm = parallel::processCommunicator();
  rt::ContextOptions context_options = rt::ContextOptions::fromEnvironment();
  if (comm.size() > 1) {
    context_options.device = parallel::rankDeviceSelector(context_options.device, comm.localRank(), comm.localSize(),
                                                          parallel::usableDevices(rt::listDevices()));
  }
  auto context = rt::Context::create(context_options);
  model::EncoderConfig ec;
  ec.trainable = true;
  if (options.half_width) ec.conv_planes = {16, 32, 64, 128, 128, 128, 128, 256, 256};
  model::Encoder encoder(*context, ec);
  std::vector<std::unique_ptr<model::RegressorHead>> heads;
  std::vector<ops::Parameter*> params = ops::parameters(encoder);
  model::RegressorHeadConfig hc;
  hc.channels = encoder.outChannels();
  hc.hidden = 2 * hc.channels;
  for (uint32_t h = 0; h < options.heads; ++h) {
    heads.push_back(std::make_unique<model::RegressorHead>(*context, hc));
    const auto p = ops::parameters(*heads.back());
    params.insert(params.end(), p.begin(), p.end());
  }
  std::vector<ops::Tensor> grads;
  for (ops::Parameter* p : params) grads.push_back(p->grad);
  const train::GradientStaging staging(grads);
  const size_t n = staging.elements();
  const double mb = double(n) * 4.0 / 1e6;
  std::vector<float> flat(n, 1.0f), copy(n);

  const double download = medianMs(comm, options.rounds, [&] { staging.download(flat); });
  const double upload = medianMs(comm, options.rounds, [&] { staging.upload(flat); });
  const double allreduce = medianMs(comm, options.rounds, [&] { comm.allreduceSum(std::span<float>(flat)); });
  const double chain = medianMs(comm, options.rounds, [&] {
    parallel::OrderedSum sum(n);
    sum.add(flat);
    const float w = 1.0f;
    flat = sum.finish(comm, std::span<const float>(&w, 1));
  });
  const double memcpy_ms = medianMs(comm, options.rounds, [&] { std::memcpy(copy.data(), flat.data(), n * 4); });
  if (!comm.isRoot()) return 0;
  const int N = comm.size();
  // A ring allreduce moves 2 (N - 1) / N of the vector through each rank (its "bus bandwidth").
  const double bus = N > 1 ? 2.0 * (N - 1) / N * mb / (allreduce / 1e3) / 1e3 : 0.0;
  std::printf("gradient exchange per step: %zu parameters (%s encoder + %u head(s)), %.1f MB, %d rank(s), %s on %s\n",
              n, options.half_width ? "demo-width" : "full-width", options.heads, mb, N, comm.transport().c_str(),
              deviceSummary(*context).c_str());
  std::printf("  staging   download %8.2f ms (%6.2f GB/s)   upload %8.2f ms (%6.2f GB/s)\n", download, mb / download,
              upload, mb / upload);
  std::printf("  allreduce %8.2f ms (bus %6.2f GB/s)   ordered chain %8.2f ms (%.2fx the allreduce)\n", allreduce, bus,
              chain, chain / std::max(allreduce, 1e-9));
  std::printf("  peer: memcpy of the same bytes %8.2f ms (%6.2f GB/s); allreduce / memcpy = %.1fx\n", memcpy_ms,
              mb / memcpy_ms, allreduce / std::max(memcpy_ms, 1e-9));
  return 0;
}

}  // namespace lightloc::bench
