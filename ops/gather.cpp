// Index building (validation, CSR inverse by a stable counting sort) and launchers for
// shaders/gather.comp. The gathered-from tensor is bound whole; outputs are row-chunked.
#include "ops/gather.h"

#include "ops/elementwise.h"
#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>

namespace lightloc::ops {

namespace {

// Mirrors `GatherParams` in shaders/gather.comp.
struct GatherParams {
  uint32_t count4, stride4, row0, accumulate;
};
static_assert(sizeof(GatherParams) == 16, "must match shaders/gather.comp");

// A 1 x values.size() I32 tensor holding `values`.
Tensor intTensor(rt::Context& context, std::string name, const std::vector<int32_t>& values) {
  Tensor t(context, std::move(name), 1, values.size(), DType::I32);
  if (!values.empty()) t.uploadInts(values);
  return t;
}

void requireWholeBinding(const char* op, const Tensor& t) {
  const auto& limits = t.context().limits();
  if (t.bytes() > std::min<uint64_t>(limits.max_texel_buffer_elements * 16, limits.max_storage_buffer_range)) {
    throw DeviceError(std::string(op) + ": " + describe(t) + " exceeds the device's binding limit");
  }
}

// Records the dispatches of one variant over row chunks of `out`.
void run(rt::Stream& stream, const char* shader, const Tensor& in, const std::vector<const Tensor*>& tables,
         Tensor& out, bool accumulate, const char* label) {
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  std::vector<K> kinds = {K::TexelVec4};
  for (size_t t = 0; t < tables.size(); ++t) kinds.push_back(K::TexelInt);
  kinds.push_back(K::Storage);
  const rt::Pipeline& pipe = ctx.pipelines().get({shader, kinds, sizeof(GatherParams), {kWorkgroup}});
  const uint64_t step = std::max<uint64_t>(ctx.limits().max_storage_buffer_range / (out.stride() * 4), 1);
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    GatherParams params{static_cast<uint32_t>(n * out.stride() / 4), static_cast<uint32_t>(out.stride() / 4),
                        static_cast<uint32_t>(r0), accumulate ? 1u : 0u};
    std::vector<rt::BufferView> views = {in.view()};
    for (const Tensor* t : tables) views.push_back(t->view());
    views.push_back(out.rowView(r0, n));
    stream.dispatchLinear(pipe, views, &params, (params.count4 + kWorkgroup - 1) / kWorkgroup, label);
  }
}

}  // namespace

GatherIndex GatherIndex::build(rt::Context& context, const std::string& name, std::span<const int32_t> index,
                               uint64_t source_rows) {
  if (source_rows > uint64_t(INT32_MAX) || index.size() > uint64_t(INT32_MAX)) {
    throw InputError("gather index '" + name + "': more than 2^31 rows");
  }
  std::vector<int32_t> offsets(source_rows + 1, 0);
  for (size_t i = 0; i < index.size(); ++i) {
    if (index[i] < 0 || uint64_t(index[i]) >= source_rows) {
      throw InputError("gather index '" + name + "': entry " + std::to_string(i) + " = " + std::to_string(index[i]) +
                       " is outside [0, " + std::to_string(source_rows) + ")");
    }
    ++offsets[index[i] + 1];
  }
  for (uint64_t j = 0; j < source_rows; ++j) offsets[j + 1] += offsets[j];
  // Stable counting sort: each group lists its output rows in ascending order.
  std::vector<int32_t> sources(index.size()), cursor(offsets.begin(), offsets.end() - 1);
  for (size_t i = 0; i < index.size(); ++i) sources[cursor[index[i]]++] = static_cast<int32_t>(i);
  GatherIndex g;
  g.index = intTensor(context, name, std::vector<int32_t>(index.begin(), index.end()));
  g.offsets = intTensor(context, name + ".offsets", offsets);
  g.sources = intTensor(context, name + ".sources", sources);
  g.source_rows = source_rows;
  return g;
}

void gatherRows(rt::Stream& stream, const Tensor& in, const GatherIndex& index, Tensor& out) {
  requireDefined("gatherRows", in, "input");
  requireDefined("gatherRows", out, "output");
  if (in.rows() != index.source_rows || out.rows() != index.size() || out.cols() != in.cols()) {
    throw Error("gatherRows: input " + describe(in) + " and output " + describe(out) + " do not fit index '" +
                index.index.name() + "' (" + std::to_string(index.size()) + " rows from " +
                std::to_string(index.source_rows) + ")");
  }
  if (out.rows() == 0 || out.cols() == 0) return;
  requireWholeBinding("gatherRows", in);
  run(stream, "gather_rows", in, {&index.index}, out, false, "gather_rows");
}

void scatterAddRows(rt::Stream& stream, const Tensor& dout, const GatherIndex& index, Tensor& din, bool accumulate) {
  requireDefined("scatterAddRows", dout, "output gradient");
  requireDefined("scatterAddRows", din, "input gradient");
  if (din.rows() != index.source_rows || dout.rows() != index.size() || dout.cols() != din.cols()) {
    throw Error("scatterAddRows: gradients " + describe(dout) + " and " + describe(din) + " do not fit index '" +
                index.index.name() + "' (" + std::to_string(index.size()) + " rows from " +
                std::to_string(index.source_rows) + ")");
  }
  if (din.rows() == 0 || din.cols() == 0) return;
  if (dout.rows() == 0) {
    if (!accumulate) fill(stream, din, 0.0f);
    return;
  }
  requireWholeBinding("scatterAddRows", dout);
  run(stream, "scatter_add_rows", dout, {&index.offsets, &index.sources}, din, accumulate, "scatter_add_rows");
}

std::vector<float> gatherReference(const std::vector<float>& in, uint64_t cols, std::span<const int32_t> index) {
  std::vector<float> out;
  out.reserve(index.size() * cols);
  for (int32_t j : index) out.insert(out.end(), in.begin() + j * cols, in.begin() + (j + 1) * cols);
  return out;
}

std::vector<float> scatterAddReference(const std::vector<float>& dout, uint64_t cols, std::span<const int32_t> index,
                                       uint64_t source_rows) {
  std::vector<double> acc(source_rows * cols, 0.0);
  for (size_t i = 0; i < index.size(); ++i)
    for (uint64_t c = 0; c < cols; ++c) acc[index[i] * cols + c] += dout[i * cols + c];
  return std::vector<float>(acc.begin(), acc.end());
}

}  // namespace lightloc::ops
