// lightloc-bench inference: Localizer stage times on a seeded random model.
#include "tools/bench/inference_bench.h"

#include "base/error.h"
#include "lightloc/localize/localizer.h"
#include "lightloc/model/lightloc_model.h"
#include "runtime/context.h"
#include "tools/bench/bench_util.h"
#include "tools/bench/synthetic_scan.h"

#include <Eigen/Core>

#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <random>
#include <vector>

namespace lightloc::bench {

int runInferenceBench(const InferenceBenchOptions& options) {
  if (options.frames == 0) throw InputError("inference bench: --frames must be at least 1");
  if (options.classes < 2) throw InputError("inference bench: --classes must be at least 2");
  auto context = rt::Context::create();
  model::EncoderConfig encoder;
  if (options.half_width) encoder.conv_planes = {16, 32, 64, 128, 128, 128, 128, 256, 256};
  const model::ModelConfig config = model::ModelConfig::released(encoder, options.classes);
  model::LightLocModel model(*context, config);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> spread(-100.0, 100.0);
  model.centres.clear();
  for (uint32_t c = 0; c < options.classes; ++c) model.centres.emplace_back(spread(rng), spread(rng), 0.0);
  // The Localizer reads a model file: a private temporary, removed at the end.
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("lightloc-bench-inference-" + std::to_string(::getpid()) + ".llt");
  model.save(file);
  struct Remove {
    std::filesystem::path p;
    ~Remove() { std::filesystem::remove(p); }
  } remove{file};
  localize::Localizer localizer(*context, file);

  const std::vector<float> xyz = options.scan.empty() ? syntheticFrame() : readKittiXyz(options.scan);
  std::printf("inference on %s, encoder %s (%llu parameters), k = %u, %s, %zu points; %u timed frames\n",
              deviceSummary(*context).c_str(), options.half_width ? "half width" : "full width",
              static_cast<unsigned long long>(model.encoder().parameterCount()), options.classes,
              options.scan.empty() ? "synthetic street frame" : options.scan.c_str(), xyz.size() / 3, options.frames);
  localize::StageTimes sum;
  uint64_t submits = 0, voxels = 0;
  for (uint32_t f = 0; f <= options.frames; ++f) {
    // Each frame moved by 0.37 m: another voxelization, the same amount of work.
    std::vector<Eigen::Vector4f> points;
    points.reserve(xyz.size() / 3);
    for (size_t i = 0; i < xyz.size(); i += 3) {
      points.emplace_back(xyz[i] + 0.37f * static_cast<float>(f), xyz[i + 1], xyz[i + 2], 0.0f);
    }
    const localize::LocalizationResult r = localizer.localize(points);
    if (f == 0) continue;  // warm-up: pipelines, allocations
    sum.voxelize_ms += r.times.voxelize_ms;
    sum.encoder_ms += r.times.encoder_ms;
    sum.heads_ms += r.times.heads_ms;
    sum.solver_ms += r.times.solver_ms;
    submits += r.submits;
    voxels += r.input_voxels;
  }
  const double n = options.frames;
  std::printf("%-10s %10s %10s %10s %10s %10s %10s %9s\n", "ms/frame", "voxelize", "encoder", "heads", "solver",
              "total", "frames/s", "submits");
  std::printf("%-10s %10.2f %10.2f %10.2f %10.2f %10.2f %10.2f %9.1f\n", "mean", sum.voxelize_ms / n,
              sum.encoder_ms / n, sum.heads_ms / n, sum.solver_ms / n, sum.total() / n, 1e3 * n / sum.total(),
              static_cast<double>(submits) / n);
  std::printf("(%llu stride-1 voxels per frame; the solver's time depends on the weights: random here)\n",
              static_cast<unsigned long long>(voxels / options.frames));
  return 0;
}

}  // namespace lightloc::bench
