// The fixed-order fold along the rank chain.
#include "lightloc/parallel/ordered_sum.h"

#include "base/error.h"

#include <string>

namespace lightloc::parallel {

void OrderedSum::add(std::span<const float> contribution) {
  if (contribution.size() != elements_) {
    throw Error("ordered sum: a contribution of " + std::to_string(contribution.size()) + " floats, not " +
                std::to_string(elements_));
  }
  units_.emplace_back(contribution.begin(), contribution.end());
}

std::vector<float> OrderedSum::finish(Communicator& comm, std::span<const float> weights) {
  if (weights.size() != units_.size()) {
    throw Error("ordered sum: " + std::to_string(weights.size()) + " weights for " + std::to_string(units_.size()) +
                " units");
  }
  std::vector<float> sum(elements_, 0.0f);
  const int rank = comm.rank(), last = comm.size() - 1;
  if (rank > 0) comm.receive(sum, rank - 1);
  for (size_t u = 0; u < units_.size(); ++u) {
    const float w = weights[u];
    const std::vector<float>& g = units_[u];
    // Written out so that no compiler may reassociate: one multiply, then one add, per element.
    for (size_t i = 0; i < elements_; ++i) {
      const float term = w * g[i];
      sum[i] = sum[i] + term;
    }
  }
  units_.clear();
  if (rank < last) comm.send(sum, rank + 1);
  comm.broadcast(sum, last);
  return sum;
}

}  // namespace lightloc::parallel
