// Whole-encoder forward and backward timing for lightloc-bench sparse (tools/bench/encoder_pass.h).
#include "tools/bench/encoder_pass.h"

#include "lightloc/model/encoder.h"
#include "ops/tensor/tensor.h"
#include "tools/bench/bench_util.h"

#include <cstdio>
#include <random>
#include <vector>

namespace lightloc::bench {

void printEncoderPass(rt::Context& ctx, ops::sparse::CoordinateManager& manager, rt::Stream& stream,
                      const std::shared_ptr<const ops::sparse::CoordinateMap>& voxels, double min_seconds) {
  model::EncoderConfig config;
  config.init = model::EncoderInit::kHeNormal;
  config.trainable = true;
  model::Encoder encoder(ctx, config);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<float> dist(-1.0f, 1.0f);
  std::vector<float> x(voxels->rows() * config.in_channels);
  for (float& v : x) v = dist(rng);
  ops::sparse::SparseTensor in{voxels,
                               ops::Tensor::fromHost(ctx, "encoder input", voxels->rows(), config.in_channels, x)};
  ops::sparse::SparseTensor out = encoder.forward(stream, manager, in);  // warm-up: maps, pipelines
  stream.submitAndWait();
  std::vector<float> dy(out.rows() * encoder.outChannels());
  for (float& v : dy) v = dist(rng) * 1e-3f;
  const ops::Tensor d_output =
      ops::Tensor::fromHost(ctx, "encoder output gradient", out.rows(), encoder.outChannels(), dy);
  ops::BackwardOptions backward;
  backward.need_input_grad = false;  // as pre-training: the scan needs no gradient
  const double fwd_ms = 1e3 * timeMedian(
                                  [&] {
                                    encoder.forward(stream, manager, in);
                                    stream.submitAndWait();
                                  },
                                  min_seconds);
  const double both_ms = 1e3 * timeMedian(
                                   [&] {
                                     encoder.forward(stream, manager, in);
                                     encoder.backwardSparse(stream, manager, d_output, backward);
                                     stream.submitAndWait();
                                   },
                                   min_seconds);
  const double bwd_ms = both_ms - fwd_ms;
  std::printf(
      "whole encoder (full width, trainable, as pre-training runs it): forward %.2f ms, forward + backward "
      "%.2f ms, backward %.2f ms = %.2fx the forward\n",
      fwd_ms, both_ms, bwd_ms, fwd_ms > 0 ? bwd_ms / fwd_ms : 0.0);
}

}  // namespace lightloc::bench
