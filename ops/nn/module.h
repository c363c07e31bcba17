// A small explicit module layer for the LightLoc heads: a Module records its forward and its
// backward into a stream, owns its parameters (value + gradient), its outputs and its input
// gradients, and lists its tensors by their PyTorch state-dict names so that weights can be saved,
// loaded and mapped one to one onto released checkpoints. No autograd: each module knows its own
// backward, and a composite (Sequential) runs its children's backwards in reverse order.
#pragma once

#include "ops/tensor/tensor.h"
#include "ops/tensor/tensor_file.h"
#include "runtime/stream.h"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace lightloc::ops {

// One trainable tensor and its gradient (same shape), owned by the module that declares it.
struct Parameter {
  std::string name;  // state-dict key, e.g. "fc1.weight"
  Tensor value;
  Tensor grad;
  bool vector = false;  // 1 x n on the device, saved with shape {n} as PyTorch stores a bias
};

// A non-trainable tensor that is saved with the weights (BatchNorm running statistics).
struct ModuleBuffer {
  std::string name;
  Tensor* value = nullptr;  // owned by the module
  bool vector = true;       // saved with shape {n}
};

// How a forward runs: training (batch statistics, dropout) or inference, and the random key
// {seed, step} (ops/philox.h) that dropout reads on the device; may be null at inference.
struct ForwardContext {
  bool training = false;
  const Tensor* random_key = nullptr;
};

// What a backward produces besides the parameter gradients.
struct BackwardOptions {
  bool need_input_grad = true;     // false for the first module of a network: skips dX
  bool accumulate_params = false;  // grad += ... instead of grad = ... (micro-batches)
};

// A differentiable building block. forward() returns an output the module owns (valid until the
// next forward); backward() must follow a forward with the same input still alive and returns the
// input gradient the module owns, or null when BackwardOptions::need_input_grad is false.
class Module {
 public:
  virtual ~Module() = default;
  // Records the forward of x (rows x in) and returns the module's output (rows x out).
  virtual const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) = 0;
  // Records the backward of the last forward for dY (rows x out); writes the parameter gradients.
  virtual const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) = 0;
  // Appends pointers to this module's parameters (owned by the module), in state-dict order.
  virtual void collectParameters(std::vector<Parameter*>& out) = 0;
  // Appends this module's non-trainable saved tensors; none by default.
  virtual void collectBuffers(std::vector<ModuleBuffer>& out) { (void)out; }
};

// A chain of modules run one after another; owns its children.
class Sequential : public Module {
 public:
  // Appends `module` and returns a reference to it (owned by the Sequential).
  template <class M>
  M& add(std::unique_ptr<M> module) {
    M& ref = *module;
    children_.push_back(std::move(module));
    return ref;
  }
  size_t size() const { return children_.size(); }
  Module& child(size_t index) { return *children_.at(index); }

  const Tensor& forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) override;
  const Tensor* backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) override;
  void collectParameters(std::vector<Parameter*>& out) override;
  void collectBuffers(std::vector<ModuleBuffer>& out) override;

 private:
  std::vector<std::unique_ptr<Module>> children_;
};

// The module's parameters in state-dict order (pointers into the module).
std::vector<Parameter*> parameters(Module& module);
// Number of trainable scalars (what PyTorch's sum(p.numel()) reports).
uint64_t parameterCount(Module& module);
// Records zeroing every parameter gradient of `module`.
void zeroGrad(rt::Stream& stream, Module& module);

// Allocates a parameter called `name` (rows x cols, or 1 x cols saved as {cols} when `vector`)
// with a zero gradient.
Parameter makeParameter(rt::Context& context, const std::string& name, uint64_t rows, uint64_t cols,
                        bool vector = false);
// (Re)allocates `t` as rows x cols called `name` unless it already has that shape (workspaces).
void ensureShape(rt::Context& context, Tensor& t, const std::string& name, uint64_t rows, uint64_t cols);

// Appends every parameter and buffer of `module` to `file`, names prefixed with `prefix`
// (e.g. "encoder."), shapes as in saveModule.
void appendModuleTensors(TensorFile& file, Module& module, const std::string& prefix);
// Uploads the tensors `prefix` + name of `file` into `module`; InputError naming `source` and the
// tensor when one is missing, has another shape, or an unknown tensor carries the prefix.
void loadModuleTensors(const TensorFile& file, Module& module, const std::string& prefix, const std::string& source);
// Writes every parameter and buffer of `module` (names as in the state dict, shapes as PyTorch
// stores them: 1-D vectors have shape {n}) and `metadata` to `path` atomically.
void saveModule(const std::filesystem::path& path, Module& module, const nlohmann::json& metadata = {});
// Loads every parameter and buffer of `module` from `path` and returns the file's metadata.
// InputError naming the file and the tensor when one is missing or has another shape or dtype.
nlohmann::json loadModule(const std::filesystem::path& path, Module& module);

}  // namespace lightloc::ops
