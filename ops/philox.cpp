// Device key handling and the raw-bits launcher for shaders/philox_bits.comp.
#include "ops/philox.h"

#include "ops/shape_check.h"
#include "ops/workgroup.h"
#include "runtime/context.h"
#include "runtime/pipeline.h"

#include <algorithm>
#include <vector>

namespace lightloc::ops {

namespace {

// Mirrors `PhiloxBitsParams` in shaders/philox_bits.comp.
struct PhiloxBitsParams {
  uint32_t count4, stride4, cols, row0, stream, purpose;
};
static_assert(sizeof(PhiloxBitsParams) == 24, "must match shaders/philox_bits.comp");

}  // namespace

Tensor makePhiloxKey(rt::Context& context, std::string name, uint32_t seed, uint32_t step) {
  Tensor key(context, std::move(name), 1, 2, DType::U32);
  setPhiloxKey(key, seed, step);
  return key;
}

void setPhiloxKey(Tensor& key, uint32_t seed, uint32_t step) {
  requirePhiloxKey("setPhiloxKey", &key);
  const std::vector<int32_t> words = {static_cast<int32_t>(seed), static_cast<int32_t>(step)};
  key.uploadInts(words);
}

void requirePhiloxKey(const char* op, const Tensor* key) {
  if (!key || !key->defined()) throw Error(std::string(op) + ": the random key tensor is undefined");
  if (key->dtype() != DType::U32 || key->rows() != 1 || key->cols() != 2) {
    throw Error(std::string(op) + ": random key " + describe(*key) + " must be a 1 x 2 U32 tensor {seed, step}");
  }
}

PhiloxKey readPhiloxKey(const Tensor& key) {
  requirePhiloxKey("readPhiloxKey", &key);
  const auto words = key.downloadInts();
  return {static_cast<uint32_t>(words[0]), static_cast<uint32_t>(words[1])};
}

void randomBits(rt::Stream& stream, const RandomStream& random, Tensor& out) {
  requirePhiloxKey("randomBits", random.key);
  requireDefined("randomBits", out, "output");
  if (out.dtype() != DType::U32) throw Error("randomBits: output " + describe(out) + " must be a U32 tensor");
  if (out.rows() == 0 || out.cols() == 0) return;
  rt::Context& ctx = out.context();
  using K = rt::BindingKind;
  const rt::Pipeline& p =
      ctx.pipelines().get({"philox_bits", {K::Uniform, K::Storage}, sizeof(PhiloxBitsParams), {kWorkgroup}});
  const uint64_t step = std::max<uint64_t>(ctx.limits().max_storage_buffer_range / (out.stride() * 4), 1);
  for (uint64_t r0 = 0; r0 < out.rows(); r0 += step) {
    const uint64_t n = std::min(step, out.rows() - r0);
    PhiloxBitsParams params{static_cast<uint32_t>(n * out.stride() / 4),
                            static_cast<uint32_t>(out.stride() / 4),
                            static_cast<uint32_t>(out.cols()),
                            static_cast<uint32_t>(r0),
                            random.stream,
                            static_cast<uint32_t>(PhiloxPurpose::Bits)};
    stream.dispatchLinear(p, {random.key->view(), out.rowView(r0, n)}, &params,
                          (params.count4 + kWorkgroup - 1) / kWorkgroup, "random_bits");
  }
}

}  // namespace lightloc::ops
