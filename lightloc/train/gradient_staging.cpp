// Flat host staging of gradient tensors.
#include "lightloc/train/gradient_staging.h"

#include "base/error.h"

#include <algorithm>
#include <string>

namespace lightloc::train {

GradientStaging::GradientStaging(std::vector<ops::Tensor> grads) : grads_(std::move(grads)) {
  for (const ops::Tensor& g : grads_) {
    offsets_.push_back(elements_);
    elements_ += g.rows() * g.cols();
  }
}

void GradientStaging::download(std::span<float> flat, const std::vector<bool>* keep) const {
  if (flat.size() < elements_) throw Error("gradient staging: a vector of " + std::to_string(flat.size()) + " floats");
  for (size_t i = 0; i < grads_.size(); ++i) {
    const size_t n = grads_[i].rows() * grads_[i].cols();
    if (keep && !keep->at(i)) {
      std::fill_n(flat.begin() + long(offsets_[i]), n, 0.0f);
      continue;
    }
    const std::vector<float> values = grads_[i].download();
    std::copy(values.begin(), values.end(), flat.begin() + long(offsets_[i]));
  }
}

void GradientStaging::upload(std::span<const float> flat) const {
  if (flat.size() < elements_) throw Error("gradient staging: a vector of " + std::to_string(flat.size()) + " floats");
  for (size_t i = 0; i < grads_.size(); ++i) {
    ops::Tensor g = grads_[i];
    g.upload(flat.subspan(offsets_[i], g.rows() * g.cols()));
  }
}

void broadcastParameters(parallel::Communicator& comm, const std::vector<ops::Parameter*>& parameters, int root) {
  if (comm.size() == 1) return;
  for (ops::Parameter* p : parameters) {
    std::vector<float> values = p->value.download();
    comm.broadcast(std::span<float>(values), root);
    p->value.upload(values);
  }
}

}  // namespace lightloc::train
