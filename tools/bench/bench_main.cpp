// lightloc-bench: performance figures of LightLoc-VK next to a peer run in the same process.
// Speed is shown here, never by timed tests.
#include "base/error.h"
#include "tools/bench/exchange_bench.h"
#include "tools/bench/gemm_bench.h"
#include "tools/bench/heads_bench.h"
#include "tools/bench/inference_bench.h"
#include "tools/bench/pretrain_bench.h"
#include "tools/bench/sparse_conv_bench.h"
#include "tools/bench/training_bench.h"

#include <CLI/CLI.hpp>

#include <Eigen/Core>

#include <cstdio>
#include <map>
#include <string>

int main(int argc, char** argv) {
  CLI::App app{"lightloc-bench: benchmarks of LightLoc-VK against peers run side by side"};
  app.require_subcommand(1);
  int threads = 2;
  app.add_option("--threads", threads, "threads of the CPU peer (Eigen)")->capture_default_str();

  lightloc::bench::GemmBenchOptions gemm;
  auto* gemm_cmd = app.add_subcommand("gemm", "GEMM GFLOP/s for LightLoc's shapes vs Eigen");
  gemm_cmd->add_option("--seconds", gemm.min_seconds, "timing budget per shape and implementation")
      ->capture_default_str();
  gemm_cmd->add_flag("--quick", gemm.quick, "only the 16384x512x512 shapes");
  gemm_cmd->add_flag(
      "--sweep", gemm.sweep,
      "compare tile configurations (interleaved rounds; with --kernels tiled, the tiled tiles and split-K)");
  gemm_cmd
      ->add_option("--sweep-shape", gemm.sweep_shape,
                   "M N K of the subgroup sweep (NN/NT: M x N x K; TN: K x N x M, the weight gradient over M rows)")
      ->expected(3);
  gemm_cmd->add_option("--kernels", gemm.kernels, "kernel families side by side: both, subgroup (cpu), tiled (gpu)")
      ->capture_default_str();

  lightloc::bench::HeadsBenchOptions heads;
  auto* heads_cmd = app.add_subcommand("heads", "regression-head training step and inference vs PyTorch CPU");
  heads_cmd->add_option("--rows", heads.rows, "rows per step")->capture_default_str();
  heads_cmd->add_option("--classes", heads.classes, "k (C = 512 + k)")->capture_default_str();
  heads_cmd->add_option("--steps", heads.steps, "timed steps after a warm-up")->capture_default_str();
  heads_cmd->add_flag("!--no-peer", heads.peer, "skip the PyTorch peer");
  heads_cmd->add_option("--torch-script", heads.torch_script, "path of tools/heads_torch.py");

  lightloc::bench::SparseBenchOptions sparse;
  auto* sparse_cmd =
      app.add_subcommand("sparse", "LightLoc encoder sparse convs per layer; exports maps for the PyTorch peer");
  sparse_cmd->add_option("--scan", sparse.scan, "KITTI .bin scan (default: a synthetic street frame)");
  sparse_cmd->add_option("--seconds", sparse.min_seconds, "timing budget per layer")->capture_default_str();
  sparse_cmd->add_option("--export", sparse.export_path, "kernel-map file for tools/sparse_conv_torch.py")
      ->capture_default_str();
  sparse_cmd->add_flag("--maps-only", sparse.maps_only,
                       "only voxelization and the encoder's maps (on demand vs prepared)");
  sparse_cmd
      ->add_option("--kernels", sparse.kernels,
                   "convolution kernel families side by side: both, subgroup (cpu), tiled (gpu)")
      ->capture_default_str();
  using lightloc::ops::sparse::SparseConvAlgorithm;
  const std::map<std::string, SparseConvAlgorithm> algorithms{
      {"auto", SparseConvAlgorithm::Auto}, {"rows", SparseConvAlgorithm::Rows}, {"pairs", SparseConvAlgorithm::Pairs}};
  sparse_cmd
      ->add_option("--algorithm", sparse.algorithm,
                   "3x3x3 layers over map rows or pair lists: auto (each layer's choice), rows, pairs")
      ->transform(CLI::CheckedTransformer(algorithms, CLI::ignore_case));

  lightloc::bench::InferenceBenchOptions inference;
  auto* inference_cmd =
      app.add_subcommand("inference", "localization stage times per frame (ms, frames/s, submits) on a random model");
  inference_cmd->add_flag("--half-width", inference.half_width, "the demo encoder's widths");
  inference_cmd->add_option("--frames", inference.frames, "timed frames after a warm-up")->capture_default_str();
  inference_cmd->add_option("--classes", inference.classes, "k (SCG classes)")->capture_default_str();
  inference_cmd->add_option("--scan", inference.scan, "KITTI .bin scan (default: a synthetic street frame)");

  lightloc::bench::TrainingBenchOptions training;
  auto* training_cmd = app.add_subcommand("training", "SCG buffer fill, SCG and SCR steps at full width (frames/s)");
  training_cmd->add_option("--manifest", training.manifest, "dataset manifest (default: the demo's scene)")
      ->capture_default_str();
  training_cmd->add_option("--frames", training.frames, "training frames to encode")->capture_default_str();
  training_cmd->add_option("--scr-steps", training.scr_steps, "timed SCR epochs of frames/frames-per-step steps")
      ->capture_default_str();
  training_cmd->add_option("--frames-per-step", training.frames_per_step, "SCR frames per step")->capture_default_str();
  training_cmd->add_flag("--half-width", training.half_width, "the demo encoder's widths");

  lightloc::bench::ExchangeBenchOptions exchange;
  auto* exchange_cmd = app.add_subcommand(
      "exchange",
      "data-parallel gradient exchange per step (run under mpirun -np N): staging, allreduce, ordered chain");
  exchange_cmd->add_flag("--half-width", exchange.half_width, "the demo encoder's widths");
  exchange_cmd->add_option("--heads", exchange.heads, "pre-training scenes (one head each)")->capture_default_str();
  exchange_cmd->add_option("--rounds", exchange.rounds, "timed rounds after a warm-up")->capture_default_str();

  lightloc::bench::PretrainBenchOptions pretrain;
  auto* pretrain_cmd =
      app.add_subcommand("pretrain", "backbone pre-training frames/s (encoder and head forward/backward, update)");
  pretrain_cmd
      ->add_option("--scene-manifest", pretrain.manifests,
                   "a pre-training scene's manifest (repeatable; "
                   "default: the demo's scene)")
      ->capture_default_str();
  pretrain_cmd->add_option("--steps", pretrain.steps, "timed steps after a warm-up")->capture_default_str();
  pretrain_cmd->add_option("--frames-per-step", pretrain.frames_per_step, "frames per scene and step")
      ->capture_default_str();
  pretrain_cmd->add_option("--voxels-per-frame", pretrain.voxels_per_frame, "sampled stride-8 voxels per frame")
      ->capture_default_str();
  pretrain_cmd->add_flag("--full-width", pretrain.full_width, "the released widths (default: the demo encoder's)");

  CLI11_PARSE(app, argc, argv);
  Eigen::setNbThreads(threads);
  try {
    if (gemm_cmd->parsed()) return lightloc::bench::runGemmBench(gemm);
    if (sparse_cmd->parsed()) return lightloc::bench::runSparseConvBench(sparse);
    if (heads_cmd->parsed()) return lightloc::bench::runHeadsBench(heads);
    if (training_cmd->parsed()) return lightloc::bench::runTrainingBench(training);
    if (inference_cmd->parsed()) return lightloc::bench::runInferenceBench(inference);
    if (exchange_cmd->parsed()) return lightloc::bench::runExchangeBench(exchange);
    if (pretrain_cmd->parsed()) return lightloc::bench::runPretrainBench(pretrain);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lightloc-bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
