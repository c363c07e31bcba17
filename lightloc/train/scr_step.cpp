// The fused regression-head training step on the ops/ operators and the module layer.
#include "lightloc/train/scr_step.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/l1_loss.h"
#include "ops/nn/module.h"

#include <algorithm>
#include <string>
#include <vector>

namespace lightloc::train {

ScrTrainStep::ScrTrainStep(rt::Context& context, model::RegressorHead& head, const ScrStepConfig& config)
    : context_(context), head_(head), config_(config) {
  ops::validateOneCycle(config.schedule);
  ops::validateAdamW(config.adamw);
  if (!(config.max_grad_norm > 0.0f)) throw InputError("scr step: max_grad_norm must be positive");
  // The regression head is built of Linear layers only, which read Parameter::value/grad at each
  // use, so it may be packed (no BatchNorm: see ops/nn/parameter_arena.h).
  arena_ = std::make_unique<ops::ParameterArena>(context, ops::parameters(head), "scr.params");
  clipper_ =
      std::make_unique<ops::GradientClipper>(context, std::vector<ops::Tensor>{arena_->grads()}, config.max_grad_norm);
  optimizer_ = std::make_unique<ops::AdamW>(context, std::vector<ops::Tensor>{arena_->values()},
                                            std::vector<ops::Tensor>{arena_->grads()}, config.adamw);
  mean_loss_ = ops::Tensor(context, "scr.mean_loss", 1, 1);
}

void ScrTrainStep::record(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target) {
  recordGradients(stream, x, target);
  recordUpdate(stream);
}

void ScrTrainStep::recordGradients(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target,
                                   float gradient_scale) {
  if (!target.defined() || target.rows() != x.rows() || target.cols() != 3) {
    throw Error("scr step: targets must be " + std::to_string(x.rows()) + " x 3 for '" + x.name() + "'");
  }
  ops::ensureShape(context_, row_loss_, "scr.row_loss", 1, x.rows());
  ops::ensureShape(context_, grad_pred_, "scr.grad_pred", x.rows(), 3);
  const ops::Tensor& pred = head_.forward(stream, x, {true, nullptr});
  ops::l1Loss(stream, pred, target, row_loss_, mean_loss_, &grad_pred_);
  if (gradient_scale != 1.0f) ops::scale(stream, grad_pred_, gradient_scale, grad_pred_);
  // The first layer's input gradient is never needed; every parameter gradient is overwritten.
  head_.backward(stream, grad_pred_, {false, false});
}

void ScrTrainStep::recordUpdate(rt::Stream& stream) {
  clipper_->recordNorm(stream);
  optimizer_->record(stream, &clipper_->state());  // the clip factor is fused into the update
}

double ScrTrainStep::setLearningRate(uint64_t schedule_step) {
  // InputError past the schedule's last step: a step count that outgrew the schedule is a bug.
  const double lr = ops::oneCycleLr(config_.schedule, schedule_step);
  optimizer_->setStep(steps_ + 1, static_cast<float>(lr));
  return lr;
}

ScrStepResult ScrTrainStep::collect(double lr, std::optional<double> loss) {
  ScrStepResult result;
  result.lr = lr;
  ++steps_;
  result.loss = loss ? *loss : mean_loss_.download()[0];
  result.grad_norm = clipper_->state().download()[0];
  return result;
}

ScrStepResult ScrTrainStep::run(rt::Stream& stream, const ops::Tensor& x, const ops::Tensor& target) {
  const double lr = setLearningRate(steps_);
  record(stream, x, target);
  const size_t dispatches = stream.pendingDispatches();
  stream.submitAndWait();
  ScrStepResult result = collect(lr);
  result.dispatches = dispatches;
  return result;
}

}  // namespace lightloc::train
