// Sequential composition, parameter bookkeeping and save/load of a module's named tensors.
#include "ops/nn/module.h"

#include "base/error.h"
#include "ops/elementwise.h"
#include "ops/tensor/tensor_file.h"

#include <cmath>
#include <set>

namespace lightloc::ops {

const Tensor& Sequential::forward(rt::Stream& stream, const Tensor& x, const ForwardContext& context) {
  if (children_.empty()) throw Error("Sequential::forward: the sequence has no modules");
  const Tensor* current = &x;
  for (auto& child : children_) current = &child->forward(stream, *current, context);
  return *current;
}

const Tensor* Sequential::backward(rt::Stream& stream, const Tensor& dy, const BackwardOptions& options) {
  if (children_.empty()) throw Error("Sequential::backward: the sequence has no modules");
  const Tensor* grad = &dy;
  for (size_t i = children_.size(); i-- > 0;) {
    BackwardOptions child_options = options;
    // Inner modules always pass a gradient on; only the first one may skip dX.
    child_options.need_input_grad = i > 0 || options.need_input_grad;
    grad = children_[i]->backward(stream, *grad, child_options);
  }
  return grad;
}

void Sequential::collectParameters(std::vector<Parameter*>& out) {
  for (auto& child : children_) child->collectParameters(out);
}

void Sequential::collectBuffers(std::vector<ModuleBuffer>& out) {
  for (auto& child : children_) child->collectBuffers(out);
}

std::vector<Parameter*> parameters(Module& module) {
  std::vector<Parameter*> out;
  module.collectParameters(out);
  return out;
}

uint64_t parameterCount(Module& module) {
  uint64_t count = 0;
  for (const Parameter* p : parameters(module)) count += p->value.numel();
  return count;
}

void zeroGrad(rt::Stream& stream, Module& module) {
  for (Parameter* p : parameters(module)) fill(stream, p->grad, 0.0f);
}

Parameter makeParameter(rt::Context& context, const std::string& name, uint64_t rows, uint64_t cols, bool vector) {
  if (vector && rows != 1) throw Error("makeParameter '" + name + "': a vector parameter has one row");
  return Parameter{name, Tensor(context, name, rows, cols), Tensor(context, name + ".grad", rows, cols), vector};
}

void ensureShape(rt::Context& context, Tensor& t, const std::string& name, uint64_t rows, uint64_t cols) {
  if (t.defined() && t.rows() == rows && t.cols() == cols) return;
  t = Tensor(context, name, rows, cols);
}

namespace {

// Every tensor a module saves, with the state-dict shape it is saved under.
struct SavedTensor {
  std::string name;
  Tensor* tensor;
  bool vector;
};

std::vector<SavedTensor> savedTensors(Module& module) {
  std::vector<SavedTensor> out;
  for (Parameter* p : parameters(module)) out.push_back({p->name, &p->value, p->vector});
  std::vector<ModuleBuffer> buffers;
  module.collectBuffers(buffers);
  for (const ModuleBuffer& b : buffers) out.push_back({b.name, b.value, b.vector});
  std::set<std::string> seen;
  for (const SavedTensor& s : out) {
    if (!seen.insert(s.name).second) throw Error("module has two tensors named '" + s.name + "'");
  }
  return out;
}

const char* dtypeName(DType dtype) { return dtype == DType::F32 ? "f32" : dtype == DType::I32 ? "i32" : "u32"; }

std::string shapeText(const std::vector<uint64_t>& shape) {
  std::string text = "[";
  for (size_t i = 0; i < shape.size(); ++i) text += (i ? ", " : "") + std::to_string(shape[i]);
  return text + "]";
}

}  // namespace

void appendModuleTensors(TensorFile& file, Module& module, const std::string& prefix) {
  for (const SavedTensor& s : savedTensors(module)) {
    NamedTensor host = toHost(*s.tensor, prefix + s.name);
    if (s.vector) host.shape = {s.tensor->cols()};
    file.tensors.push_back(std::move(host));
  }
}

void loadModuleTensors(const TensorFile& file, Module& module, const std::string& prefix, const std::string& source) {
  const std::vector<SavedTensor> wanted = savedTensors(module);
  std::set<std::string> known;
  // Check every shape before uploading anything, so that a refused file leaves the module intact.
  std::vector<const NamedTensor*> found;
  for (const SavedTensor& s : wanted) {
    const std::string name = prefix + s.name;
    known.insert(name);
    const NamedTensor& host = file.get(name, source);
    const std::vector<uint64_t> expected =
        s.vector ? std::vector<uint64_t>{s.tensor->cols()} : std::vector<uint64_t>{s.tensor->rows(), s.tensor->cols()};
    if (host.shape != expected) {
      throw InputError(source + ": tensor '" + name + "' has shape " + shapeText(host.shape) + ", expected " +
                       shapeText(expected));
    }
    if (host.dtype != s.tensor->dtype()) {
      throw InputError(source + ": tensor '" + name + "' has dtype " + dtypeName(host.dtype) + ", expected " +
                       dtypeName(s.tensor->dtype()));
    }
    // A NaN or infinite weight would poison every output silently: refuse the file by name.
    if (host.dtype == DType::F32) {
      const std::vector<float> values = host.floats();
      for (size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i])) {
          throw InputError(source + ": tensor '" + name + "' holds a NaN or infinite value (element " +
                           std::to_string(i) + ")");
        }
      }
    }
    found.push_back(&host);
  }
  for (const NamedTensor& t : file.tensors) {
    if (t.name.rfind(prefix, 0) == 0 && !known.count(t.name)) {
      throw InputError(source + ": unexpected tensor '" + t.name + "' for this module");
    }
  }
  for (size_t i = 0; i < wanted.size(); ++i) toDevice(*found[i], *wanted[i].tensor, source);
}

void saveModule(const std::filesystem::path& path, Module& module, const nlohmann::json& metadata) {
  TensorFile file;
  file.metadata = metadata.is_null() ? nlohmann::json::object() : metadata;
  appendModuleTensors(file, module, "");
  writeTensorFile(path, file);
}

nlohmann::json loadModule(const std::filesystem::path& path, Module& module) {
  TensorFile file = readTensorFile(path);
  loadModuleTensors(file, module, "", path.string());
  return file.metadata;
}

}  // namespace lightloc::ops
