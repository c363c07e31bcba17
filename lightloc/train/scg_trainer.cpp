// The classification head's training loop over the SCG feature buffer.
#include "lightloc/train/scg_trainer.h"

#include "base/error.h"
#include "ops/cross_entropy.h"
#include "ops/nn/module.h"
#include "ops/philox.h"

#include <algorithm>
#include <chrono>
#include <numeric>
#include <random>

namespace lightloc::train {

ScgTrainer::ScgTrainer(rt::Context& context, model::ClassifierHead& head, const RowStore& buffer,
                       std::vector<int32_t> labels, const ScgConfig& config)
    : ScgTrainer(context, head, head.config().classes, buffer, std::move(labels), config) {}

ScgTrainer::ScgTrainer(rt::Context& context, ops::Module& head, uint64_t classes_out, const RowStore& buffer,
                       std::vector<int32_t> labels, const ScgConfig& config)
    : context_(context), head_(head), buffer_(buffer), labels_(std::move(labels)), config_(config) {
  if (buffer.rows() < 2) throw InputError("SCG: the feature buffer needs at least 2 frames (BatchNorm statistics)");
  if (labels_.size() != buffer.rows()) throw Error("SCG: one label per buffer row is needed");
  const int32_t classes = static_cast<int32_t>(classes_out);
  for (size_t i = 0; i < labels_.size(); ++i) {
    if (labels_[i] < 0 || labels_[i] >= classes) {
      throw InputError("SCG: label " + std::to_string(labels_[i]) + " of buffer row " + std::to_string(i) +
                       " is outside [0, " + std::to_string(classes) + ")");
    }
  }
  if (config.epochs == 0 || config.batch < 2) throw InputError("SCG: epochs must be >= 1 and batch >= 2");
  batch_ = static_cast<uint32_t>(std::min<uint64_t>(config.batch, buffer.rows()));
  steps_per_epoch_ = buffer.rows() / batch_;
  schedule_.max_lr = config.max_lr;
  schedule_.total_steps = steps_per_epoch_ * config.epochs;
  ops::validateOneCycle(schedule_);
  std::vector<ops::Tensor> values, grads;
  for (ops::Parameter* p : ops::parameters(head)) {
    values.push_back(p->value);
    grads.push_back(p->grad);
  }
  optimizer_ = std::make_unique<ops::AdamW>(context, values, grads, config.adamw);
  x_ = ops::Tensor(context, "scg.batch", batch_, buffer.cols());
  labels_dev_ = ops::Tensor(context, "scg.labels", 1, batch_, ops::DType::I32);
  loss_ = ops::Tensor(context, "scg.loss", 1, 1);
  correct_ = ops::Tensor(context, "scg.correct", 1, 1, ops::DType::I32);
  grad_logits_ = ops::Tensor(context, "scg.grad_logits", batch_, classes_out);
  random_key_ = ops::makePhiloxKey(context, "scg.dropout_key", static_cast<uint32_t>(config.seed), 0);
}

ScgEpoch ScgTrainer::runEpoch(uint32_t epoch, const std::function<void(uint64_t, uint64_t, double)>& step_done) {
  const auto start = std::chrono::steady_clock::now();
  ScgEpoch result;
  result.epoch = epoch;
  std::mt19937_64 rng(config_.seed * 1000003ULL + epoch);
  std::vector<uint64_t> order(buffer_.rows());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  rt::Stream stream(context_);
  uint64_t correct = 0;
  for (uint64_t s = 0; s < steps_per_epoch_; ++s) {
    // The batch's rows, ordered by chunk for the gather; their labels follow the same order.
    std::vector<uint64_t> rows(order.begin() + static_cast<std::ptrdiff_t>(s * batch_),
                               order.begin() + static_cast<std::ptrdiff_t>((s + 1) * batch_));
    std::sort(rows.begin(), rows.end());
    std::vector<int32_t> labels(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) labels[i] = labels_[rows[i]];
    labels_dev_.uploadInts(labels);
    ops::setPhiloxKey(random_key_, static_cast<uint32_t>(config_.seed), static_cast<uint32_t>(steps_));
    const double lr = ops::oneCycleLr(schedule_, std::min(steps_, schedule_.total_steps - 1));
    optimizer_->setStep(steps_ + 1, static_cast<float>(lr));
    const RowGather plan = buffer_.plan(rows);
    buffer_.gather(stream, plan, x_);
    const ops::Tensor& logits = head_.forward(stream, x_, {true, &random_key_});
    ops::crossEntropy(stream, logits, labels_dev_, config_.label_smoothing, loss_, correct_, &grad_logits_);
    head_.backward(stream, grad_logits_, {false, false});
    optimizer_->record(stream);
    stream.submitAndWait();
    ++steps_;
    const double loss = loss_.download()[0];
    correct += static_cast<uint64_t>(correct_.downloadInts()[0]);
    result.loss += loss;
    result.lr_end = lr;
    if (step_done) step_done(s + 1, steps_per_epoch_, loss);
  }
  result.steps = steps_per_epoch_;
  result.loss /= static_cast<double>(std::max<uint64_t>(1, steps_per_epoch_));
  result.accuracy =
      static_cast<double>(correct) / static_cast<double>(std::max<uint64_t>(1, steps_per_epoch_ * batch_));
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace lightloc::train
