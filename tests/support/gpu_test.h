// Fixture for tests that run shaders: one Vulkan context per test process (each ctest test is
// its own process), with the validation layer on when LIGHTLOC_VALIDATION=1 (always under ctest);
// any validation message during a test fails it.
#pragma once

#include "ops/tensor/tensor.h"
#include "runtime/context.h"
#include "runtime/stream.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <vector>

namespace lightloc::test {

class GpuTest : public ::testing::Test {
 protected:
  // The process-wide context (created on first use).
  static rt::Context& context();
  void SetUp() override;
  void TearDown() override;

  // A fresh stream on the context.
  rt::Stream stream() { return rt::Stream(context()); }

 private:
  uint64_t validation_before_ = 0;
};

// Uniform random floats in [lo, hi) from a seeded generator.
std::vector<float> randomFloats(size_t n, uint64_t seed, float lo = -1.0f, float hi = 1.0f);

// Largest |a - b| / (atol + rtol * |b|) over the elements; <= 1 means within tolerance.
double toleranceRatio(const std::vector<float>& got, const std::vector<float>& want, double rtol, double atol);

// Asserts element-wise closeness with a message naming the worst element.
void expectClose(const std::vector<float>& got, const std::vector<float>& want, double rtol, double atol,
                 const char* what);

}  // namespace lightloc::test
