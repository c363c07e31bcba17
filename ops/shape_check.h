// Shape checks shared by the operator launchers; errors name the operator and the tensors.
#pragma once

#include "base/error.h"
#include "ops/tensor/tensor.h"

#include <string>

namespace lightloc::ops {

// "name (rows x cols)", for error messages.
inline std::string describe(const Tensor& t) {
  return "'" + t.name() + "' (" + std::to_string(t.rows()) + " x " + std::to_string(t.cols()) + ")";
}

// Throws unless `t` is defined.
inline void requireDefined(const char* op, const Tensor& t, const char* role) {
  if (!t.defined()) throw Error(std::string(op) + ": " + role + " tensor is undefined");
}

// Throws unless a and b have the same shape.
inline void requireSameShape(const char* op, const Tensor& a, const Tensor& b) {
  requireDefined(op, a, "first");
  requireDefined(op, b, "second");
  if (a.rows() != b.rows() || a.cols() != b.cols()) {
    throw Error(std::string(op) + ": shapes differ: " + describe(a) + " vs " + describe(b));
  }
}

}  // namespace lightloc::ops
