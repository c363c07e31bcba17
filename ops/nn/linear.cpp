// Linear forward and backward as GEMMs; the bias gradient rides along the weight gradient.
#include "ops/nn/linear.h"

#include "ops/elementwise.h"
#include "ops/gemm.h"
#include "ops/reduce.h"
#include "ops/shape_check.h"

#include <memory>
#include <string>

namespace lightloc::ops {

namespace {

void checkWeight(const char* op, const Tensor& x, const Tensor& weight) {
  requireDefined(op, x, "input");
  requireDefined(op, weight, "weight");
  if (weight.cols() != x.cols()) {
    throw Error(std::string(op) + ": weight " + describe(weight) + " must have " + std::to_string(x.cols()) +
                " columns for input " + describe(x));
  }
}

void requireShape(const char* op, const Tensor& t, uint64_t rows, uint64_t cols, const char* what) {
  requireDefined(op, t, what);
  if (t.rows() != rows || t.cols() != cols) {
    throw Error(std::string(op) + ": " + what + " " + describe(t) + " must be " + std::to_string(rows) + " x " +
                std::to_string(cols));
  }
}

}  // namespace

void linearForward(rt::Stream& stream, const Tensor& x, const Tensor& weight, const Tensor* bias, Tensor& y,
                   bool relu) {
  checkWeight("linearForward", x, weight);
  requireShape("linearForward", y, x.rows(), weight.rows(), "output");
  if (bias) requireShape("linearForward", *bias, 1, weight.rows(), "bias");
  GemmEpilogue epilogue;
  epilogue.bias = bias;
  epilogue.relu = relu;
  gemm(stream, Transpose::NT, x, weight, y, epilogue);
}

void linearBackward(rt::Stream& stream, const Tensor& x, const Tensor& weight, const Tensor& dy,
                    const LinearGradients& grads) {
  checkWeight("linearBackward", x, weight);
  requireShape("linearBackward", dy, x.rows(), weight.rows(), "output gradient");
  if (grads.input) {
    requireShape("linearBackward", *grads.input, x.rows(), x.cols(), "input gradient");
    if (grads.input_mask) requireShape("linearBackward", *grads.input_mask, x.rows(), x.cols(), "input mask");
    GemmEpilogue e;
    e.accumulate = grads.accumulate_input;
    e.mask = grads.input_mask;
    gemm(stream, Transpose::NN, dy, weight, *grads.input, e);
  }
  if (grads.bias) requireShape("linearBackward", *grads.bias, 1, weight.rows(), "bias gradient");
  if (grads.weight) {
    requireShape("linearBackward", *grads.weight, weight.rows(), weight.cols(), "weight gradient");
    GemmEpilogue e;
    e.accumulate = grads.accumulate_params;
    e.a_sums = grads.bias;  // db = dY^T 1, from the dY values the weight gradient loads anyway
    gemm(stream, Transpose::TN, dy, x, *grads.weight, e);
    return;
  }
  if (grads.bias) {
    if (!grads.accumulate_params) {
      sumColumns(stream, dy, *grads.bias);
      return;
    }
    // sumColumns overwrites its output: sum into a temporary, then add.
    Tensor batch(dy.context(), grads.bias->name() + ".batch", 1, weight.rows());
    sumColumns(stream, dy, batch);
    add(stream, *grads.bias, batch, *grads.bias);
  }
}

std::vector<float> linearReference(const std::vector<float>& x, const std::vector<float>& weight,
                                   const std::vector<float>* bias, uint64_t rows, uint64_t in, uint64_t out,
                                   bool relu) {
  std::vector<float> y(rows * out);
  for (uint64_t r = 0; r < rows; ++r) {
    for (uint64_t o = 0; o < out; ++o) {
      double acc = bias ? double((*bias)[o]) : 0.0;
      for (uint64_t i = 0; i < in; ++i) acc += double(x[r * in + i]) * double(weight[o * in + i]);
      y[r * out + o] = static_cast<float>(relu && acc < 0.0 ? 0.0 : acc);
    }
  }
  return y;
}

}  // namespace lightloc::ops
