// GPU test fixture and numeric helpers.
#include "tests/support/gpu_test.h"

#include <cmath>
#include <random>

namespace lightloc::test {

rt::Context& GpuTest::context() {
  static std::unique_ptr<rt::Context> ctx = rt::Context::create();
  return *ctx;
}

void GpuTest::SetUp() { validation_before_ = context().validationMessageCount(); }

void GpuTest::TearDown() {
  EXPECT_EQ(context().validationMessageCount(), validation_before_)
      << "the Vulkan validation layer reported problems during this test (see stderr)";
}

std::vector<float> randomFloats(size_t n, uint64_t seed, float lo, float hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> dist(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = dist(rng);
  return v;
}

double toleranceRatio(const std::vector<float>& got, const std::vector<float>& want, double rtol, double atol) {
  if (got.size() != want.size()) return INFINITY;
  double worst = 0.0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double err = std::abs(double(got[i]) - double(want[i]));
    const double r = err / (atol + rtol * std::abs(double(want[i])));
    if (!(r <= worst)) worst = std::isnan(r) ? INFINITY : r;
  }
  return worst;
}

void expectClose(const std::vector<float>& got, const std::vector<float>& want, double rtol, double atol,
                 const char* what) {
  ASSERT_EQ(got.size(), want.size()) << what << ": size mismatch";
  size_t worst_i = 0;
  double worst = 0.0;
  for (size_t i = 0; i < got.size(); ++i) {
    const double err = std::abs(double(got[i]) - double(want[i]));
    double r = err / (atol + rtol * std::abs(double(want[i])));
    if (std::isnan(r)) r = INFINITY;
    if (r > worst) {
      worst = r;
      worst_i = i;
    }
  }
  EXPECT_LE(worst, 1.0) << what << ": element " << worst_i << " is " << got[worst_i] << ", expected " << want[worst_i]
                        << " (rtol " << rtol << ", atol " << atol << ")";
}

}  // namespace lightloc::test
