// The level-2 head's conditioning pass over the SCG buffer and its training loop.
#include "lightloc/train/fine_classification.h"

#include "base/error.h"
#include "ops/concat.h"

#include <algorithm>
#include <chrono>
#include <numeric>

namespace lightloc::train {

namespace {

// Rows per conditioning step: enough to amortise a submit, small next to any chunk.
constexpr uint64_t kConditionRows = 2048;

}  // namespace

std::unique_ptr<RowStore> conditionedBuffer(rt::Context& context, model::ClassifierHead& level1,
                                            const RowStore& pooled) {
  const uint64_t k1 = level1.config().classes;
  auto out = std::make_unique<RowStore>(context, "fine.conditioned", k1 + pooled.cols());
  const uint64_t step = std::min(kConditionRows, out->rowsPerChunk());
  for (uint64_t r0 = 0; r0 < pooled.rows(); r0 += step) {
    const uint64_t n = std::min(step, pooled.rows() - r0);
    std::vector<uint64_t> rows(n);
    std::iota(rows.begin(), rows.end(), r0);
    ops::Tensor features(context, "fine.features", n, pooled.cols());
    rt::Stream stream(context);
    pooled.gather(stream, pooled.plan(rows), features);
    const ops::Tensor& logits = level1.forward(stream, features, {false, nullptr});
    stream.submitAndWait();
    const std::vector<float> probabilities = model::softmaxRows(logits.download(), n, k1);
    ops::Tensor p = ops::Tensor::fromHost(context, "fine.probabilities", n, k1, probabilities);
    ops::Tensor joined(context, "fine.rows", n, k1 + pooled.cols());
    ops::concatColumns(stream, p, features, joined);
    out->append(stream, joined);
    stream.submitAndWait();
  }
  return out;
}

FineTrainingResult trainFineClassifier(rt::Context& context, model::ClassifierHead& level1,
                                       model::HierarchicalHead& head, const RowStore& pooled,
                                       std::vector<int32_t> level2_labels, const ScgConfig& config,
                                       const std::function<void(uint64_t, uint64_t, double)>& step_done) {
  const auto start = std::chrono::steady_clock::now();
  if (head.config().level1_classes != level1.config().classes || head.config().in_features != pooled.cols()) {
    throw Error("fine classification: the level-2 head's widths do not match the level-1 head and the buffer");
  }
  const std::unique_ptr<RowStore> conditioned = conditionedBuffer(context, level1, pooled);
  ScgTrainer trainer(context, head, head.config().classes, *conditioned, std::move(level2_labels), config);
  FineTrainingResult result;
  const uint64_t per_epoch = trainer.stepsPerEpoch();
  for (uint32_t e = 0; e < config.epochs; ++e) {
    const ScgEpoch r = trainer.runEpoch(e, [&](uint64_t done, uint64_t total, double loss) {
      if (step_done) step_done(e * per_epoch + done, config.epochs * total, loss);
    });
    result.epochs.push_back({{"epoch", e},
                             {"loss", r.loss},
                             {"accuracy", r.accuracy},
                             {"steps", r.steps},
                             {"lr", r.lr_end},
                             {"seconds", r.seconds}});
    result.final_accuracy = r.accuracy;
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightloc::train
