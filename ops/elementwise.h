// Elementwise operators on tensors of equal shape: fill, copy, add, scale, axpy. Each records into
// a Stream; nothing runs until the stream is submitted.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/stream.h"

#include <vector>

namespace lightloc::ops {

// out = value in every valid element (padding stays zero).
void fill(rt::Stream& stream, Tensor& out, float value);
// out = in (same shape).
void copy(rt::Stream& stream, const Tensor& in, Tensor& out);
// out = a + b (same shapes; out may alias a or b).
void add(rt::Stream& stream, const Tensor& a, const Tensor& b, Tensor& out);
// out = s * a (out may alias a).
void scale(rt::Stream& stream, const Tensor& a, float s, Tensor& out);
// y = y + s * x.
void axpy(rt::Stream& stream, float s, const Tensor& x, Tensor& y);

// CPU references (double accumulation) used by the tests.
std::vector<float> addReference(const std::vector<float>& a, const std::vector<float>& b);
std::vector<float> scaleReference(const std::vector<float>& a, float s);
std::vector<float> axpyReference(float s, const std::vector<float>& x, const std::vector<float>& y);

}  // namespace lightloc::ops
