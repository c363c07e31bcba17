// The level-2 head: hyper network -> FiLM -> MLP, and the host-side hierarchical decision.
#include "lightloc/model/hierarchical_head.h"

#include "base/error.h"
#include "ops/concat.h"
#include "ops/film.h"

#include <algorithm>
#include <cmath>
#include <random>

namespace lightloc::model {

HierarchicalHead::HierarchicalHead(rt::Context& context, const HierarchicalHeadConfig& config) : config_(config) {
  if (!config.in_features || !config.level1_classes || !config.classes || !config.hyper_hidden || !config.hidden) {
    throw InputError(
        "hierarchical head: in_features, level1_classes, classes, hyper_hidden and hidden must be positive");
  }
  std::mt19937_64 rng(config.seed);
  using namespace ops;
  hyper_.add(std::make_unique<LinearLayer>(context, "hyper1", config.level1_classes, config.hyper_hidden, true, rng));
  hyper_.add(std::make_unique<LinearLayer>(context, "hyper2", config.hyper_hidden, 2 * config.in_features, false, rng));
  mlp_.add(std::make_unique<LinearLayer>(context, "fc1", config.in_features, config.hidden, false, rng));
  mlp_.add(std::make_unique<BatchNormLayer>(context, "norm1", config.hidden, true));
  mlp_.add(std::make_unique<LinearLayer>(context, "fc2", config.hidden, config.classes, false, rng));
}

const ops::Tensor& HierarchicalHead::forward(rt::Stream& stream, const ops::Tensor& x,
                                             const ops::ForwardContext& context) {
  if (!x.defined() || x.cols() != inputWidth()) {
    throw Error("hierarchical head: input must have k1 + C = " + std::to_string(inputWidth()) + " columns");
  }
  rt::Context& ctx = stream.context();
  const uint64_t rows = x.rows();
  ops::ensureShape(ctx, probabilities_, "cls2.probabilities", rows, config_.level1_classes);
  ops::ensureShape(ctx, features_, "cls2.features", rows, config_.in_features);
  ops::ensureShape(ctx, modulated_, "cls2.modulated", rows, config_.in_features);
  ops::splitColumns(stream, x, &probabilities_, &features_);
  modulation_ = &hyper_.forward(stream, probabilities_, context);
  ops::filmForward(stream, features_, *modulation_, modulated_);
  return mlp_.forward(stream, modulated_, context);
}

const ops::Tensor* HierarchicalHead::backward(rt::Stream& stream, const ops::Tensor& dy,
                                              const ops::BackwardOptions& options) {
  if (!modulation_) throw Error("hierarchical head: backward() before forward()");
  rt::Context& ctx = stream.context();
  const uint64_t rows = features_.rows();
  const ops::Tensor* grad_modulated = mlp_.backward(stream, dy, {true, options.accumulate_params});
  ops::ensureShape(ctx, grad_modulation_, "cls2.grad_modulation", rows, 2 * config_.in_features);
  ops::Tensor* grad_features = nullptr;
  if (options.need_input_grad) {
    ops::ensureShape(ctx, grad_features_, "cls2.grad_features", rows, config_.in_features);
    grad_features = &grad_features_;
  }
  ops::filmBackward(stream, *grad_modulated, features_, *modulation_, grad_features, &grad_modulation_);
  const ops::Tensor* grad_probabilities =
      hyper_.backward(stream, grad_modulation_, {options.need_input_grad, options.accumulate_params});
  if (!options.need_input_grad) return nullptr;
  ops::ensureShape(ctx, input_grad_, "cls2.input_grad", rows, inputWidth());
  ops::concatColumns(stream, *grad_probabilities, grad_features_, input_grad_);
  return &input_grad_;
}

void HierarchicalHead::collectParameters(std::vector<ops::Parameter*>& out) {
  hyper_.collectParameters(out);
  mlp_.collectParameters(out);
}

void HierarchicalHead::collectBuffers(std::vector<ops::ModuleBuffer>& out) {
  hyper_.collectBuffers(out);
  mlp_.collectBuffers(out);
}

std::vector<float> softmaxRows(const std::vector<float>& logits, uint64_t frames, uint64_t classes) {
  if (logits.size() != frames * classes) throw Error("softmaxRows: logits do not hold frames x classes values");
  std::vector<float> out(logits.size());
  for (uint64_t f = 0; f < frames; ++f) {
    const float* row = logits.data() + f * classes;
    const double top = *std::max_element(row, row + classes);
    double sum = 0.0;
    for (uint64_t c = 0; c < classes; ++c) sum += std::exp(double(row[c]) - top);
    for (uint64_t c = 0; c < classes; ++c)
      out[f * classes + c] = static_cast<float>(std::exp(double(row[c]) - top) / sum);
  }
  return out;
}

std::vector<HierarchicalClass> hierarchicalClasses(const std::vector<float>& level1_logits,
                                                   const std::vector<float>& level2_logits, uint64_t frames,
                                                   uint64_t k1, uint64_t k2) {
  const std::vector<float> p1 = softmaxRows(level1_logits, frames, k1);
  const std::vector<float> p2 = softmaxRows(level2_logits, frames, k2);
  std::vector<HierarchicalClass> out(frames);
  for (uint64_t f = 0; f < frames; ++f) {
    const float* r1 = p1.data() + f * k1;
    const float* r2 = p2.data() + f * k2;
    HierarchicalClass& h = out[f];
    h.level1 = static_cast<uint32_t>(std::max_element(r1, r1 + k1) - r1);
    h.level2 = static_cast<uint32_t>(std::max_element(r2, r2 + k2) - r2);
    h.fine = static_cast<uint32_t>(h.level1 * k2 + h.level2);
    h.confidence = double(r1[h.level1]) * double(r2[h.level2]);
  }
  return out;
}

}  // namespace lightloc::model
