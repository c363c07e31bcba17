// Packing of a module's parameters into one flat value tensor and one flat gradient tensor.
#include "ops/nn/parameter_arena.h"

#include "base/error.h"
#include "ops/shape_check.h"
#include "runtime/context.h"
#include "runtime/stream.h"

#include <set>

namespace lightloc::ops {

namespace {

// Throws when `t` (a whole buffer, not a view) is also held by some other Tensor handle: the
// holder would keep using the old memory after the parameter is re-pointed at the arena.
void requireSoleHolder(const Tensor& t, const std::string& parameter, const char* role, const std::string& arena) {
  if (t.isPartialView() || t.memoryHandles() <= 1) return;
  throw Error("parameter arena '" + arena + "': the " + role + " of parameter '" + parameter + "' (tensor '" +
              t.name() + "') is also held elsewhere (" + std::to_string(t.memoryHandles() - 1) +
              " other handles), which would keep using the old memory after packing: a BatchNormLayer "
              "(its BatchNorm1d shares gamma/beta) must not be packed, and optimizers or clippers must be "
              "built after packing");
}

}  // namespace

uint64_t ParameterArena::regionElements(uint64_t rows, uint64_t cols) {
  const uint64_t elements = rows * paddedStride(cols);
  return (elements + kRegionAlignment - 1) / kRegionAlignment * kRegionAlignment;
}

ParameterArena::ParameterArena(rt::Context& context, std::vector<Parameter*> parameters, const std::string& name) {
  if (parameters.empty()) throw Error("parameter arena '" + name + "': no parameters to pack");
  std::set<const Parameter*> seen;
  uint64_t total = 0;
  for (const Parameter* p : parameters) {
    if (!p) throw Error("parameter arena '" + name + "': null parameter");
    const std::string what = "parameter arena '" + name + "': parameter '" + p->name + "'";
    if (!seen.insert(p).second) throw Error(what + " is listed twice");
    if (!p->value.defined() || !p->grad.defined()) throw Error(what + " has an undefined value or gradient");
    if (p->value.dtype() != DType::F32 || p->grad.dtype() != DType::F32) throw Error(what + " must be F32");
    if (p->grad.rows() != p->value.rows() || p->grad.cols() != p->value.cols()) {
      throw Error(what + ": value " + describe(p->value) + " and gradient " + describe(p->grad) + " differ in shape");
    }
    requireSoleHolder(p->value, p->name, "value", name);
    requireSoleHolder(p->grad, p->name, "gradient", name);
    offsets_.push_back(total);
    total += regionElements(p->value.rows(), p->value.cols());
  }
  // Zero-filled on allocation: the gaps between regions and the rows' padding start (and stay) zero.
  values_ = Tensor(context, name + ".values", 1, total);
  grads_ = Tensor(context, name + ".grads", 1, total);

  std::vector<Tensor> values, grads;
  for (size_t i = 0; i < parameters.size(); ++i) {
    const Parameter& p = *parameters[i];
    values.push_back(values_.subTensor(offsets_[i], p.value.rows(), p.value.cols()));
    grads.push_back(grads_.subTensor(offsets_[i], p.value.rows(), p.value.cols()));
  }
  // One submit for all copies; the old tensors are freed when the Parameters let go of them below
  // (unless a previous arena still holds them).
  rt::Stream stream(context);
  for (size_t i = 0; i < parameters.size(); ++i) {
    stream.copy(parameters[i]->value.view(), values[i].view());
    stream.copy(parameters[i]->grad.view(), grads[i].view());
  }
  stream.submitAndWait();
  for (size_t i = 0; i < parameters.size(); ++i) {
    parameters[i]->value = values[i];
    parameters[i]->grad = grads[i];
  }
}

}  // namespace lightloc::ops
