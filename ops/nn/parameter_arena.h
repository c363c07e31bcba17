// A flat arena for a module's parameters: every Parameter's value (and gradient) is copied into one
// region of a single 1 x total tensor and the Parameter is re-pointed at its region (a subTensor
// view), so the module keeps working unchanged while AdamW and GradientClipper see one tensor each
// and a step's optimizer work is one AdamW dispatch plus one norm and one finish dispatch on every
// device, instead of one or more per parameter tensor.
//
// ONLY for modules whose layers read their parameters through Parameter::value / Parameter::grad
// at each use (LinearLayer, ResidualBlock, the heads built from them). A layer that keeps its own
// handle on a parameter's memory would go on using the old memory after packing: BatchNormLayer
// shares gamma/beta with its BatchNorm1d and must NOT be packed. The constructor refuses what it
// can detect: a parameter whose whole-buffer value or gradient is also held by another Tensor
// handle (BatchNormLayer, an optimizer or clipper built on the old tensors). A module that an
// earlier arena packed may be packed again (its parameters are views); that earlier arena, and
// every optimizer built on it, must not be used afterwards.
//
// Layout: regions one after another in the order given, each starting at a multiple of
// kRegionAlignment floats (256 bytes, so every view binds on every device); the gaps and every
// row's padding are zero and stay zero (AdamW and the clipper treat zeros as zeros). The whole
// arena is one binding, so it must fit the device's storage-binding limit (128 MiB on lavapipe).
#pragma once

#include "ops/nn/module.h"
#include "ops/tensor/tensor.h"

#include <cstdint>
#include <string>
#include <vector>

namespace lightloc::rt {
class Context;
}

namespace lightloc::ops {

class ParameterArena {
 public:
  // Floats each region is aligned to (kSubTensorAlignmentBytes / 4).
  static constexpr uint64_t kRegionAlignment = kSubTensorAlignmentBytes / 4;

  // Packs `parameters` (not owned; they must outlive their use through this arena) into two
  // zero-filled arenas "<name>.values" and "<name>.grads", copies each current value and gradient
  // there with one synchronous device copy, and re-points every Parameter at its region. Error
  // naming the parameter for a null, duplicate, undefined, non-F32, mis-shaped or shared one.
  ParameterArena(rt::Context& context, std::vector<Parameter*> parameters, const std::string& name);

  // 1 x total: every parameter value in its region (give this to AdamW).
  const Tensor& values() const { return values_; }
  // 1 x total: every gradient in its region (give this to AdamW and GradientClipper).
  const Tensor& grads() const { return grads_; }
  // Parameters packed (tensors, not scalars: ops::parameterCount(Module) counts scalars).
  size_t parameterCount() const { return offsets_.size(); }
  // First element of parameter `index`'s region in values() and grads().
  uint64_t offset(size_t index) const { return offsets_.at(index); }

  // Region size in floats of a rows x cols parameter, padded rows included, rounded up to the
  // alignment (what the layout gives each parameter).
  static uint64_t regionElements(uint64_t rows, uint64_t cols);

 private:
  Tensor values_, grads_;
  std::vector<uint64_t> offsets_;
};

}  // namespace lightloc::ops
