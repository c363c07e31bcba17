// One-cycle learning-rate schedule against the values PyTorch's OneCycleLR gives.
#include "ops/nn/schedule.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cmath>

namespace lightloc::ops {
namespace {

OneCycleConfig lightlocConfig(uint64_t total) {
  OneCycleConfig c;
  c.max_lr = 5e-3;
  c.total_steps = total;
  return c;
}

TEST(OneCycleTest, StartPeakAndEndValues) {
  const OneCycleConfig c = lightlocConfig(1000);
  EXPECT_NEAR(oneCycleLr(c, 0), 2e-4, 1e-18);    // max_lr / 25
  EXPECT_NEAR(oneCycleLr(c, 299), 5e-3, 1e-18);  // the peak is at pct_start * total - 1 (PyTorch)
  EXPECT_LT(oneCycleLr(c, 300), 5e-3);
  EXPECT_NEAR(oneCycleLr(c, 999), 2e-8, 1e-22);  // 2e-4 / 1e4
}

TEST(OneCycleTest, IntermediateValuesFollowTheCosine) {
  const OneCycleConfig c = lightlocConfig(1000);
  // Values computed by hand from PyTorch's formula: end + (start - end) / 2 * (cos(pi * pct) + 1).
  // Step 100 of the warm-up [0, 299]: pct = 100/299.
  const double pct_up = 100.0 / 299.0;
  EXPECT_NEAR(oneCycleLr(c, 100), 5e-3 + (2e-4 - 5e-3) / 2 * (std::cos(M_PI * pct_up) + 1), 1e-18);
  // Step 649 of the annealing [299, 999]: pct = 350/700 = 0.5, halfway between max and min.
  EXPECT_NEAR(oneCycleLr(c, 649), (5e-3 + 2e-8) / 2, 1e-17);
}

TEST(OneCycleTest, PhasesAreMonotone) {
  const OneCycleConfig c = lightlocConfig(1000);
  for (uint64_t s = 1; s < 1000; ++s) {
    if (s <= 299) {
      EXPECT_GT(oneCycleLr(c, s), oneCycleLr(c, s - 1)) << "step " << s;
    } else {
      EXPECT_LT(oneCycleLr(c, s), oneCycleLr(c, s - 1)) << "step " << s;
    }
  }
}

TEST(OneCycleTest, LightlocClassifierSchedule) {
  // 50 epochs x 312 steps (released classifier training): peak at step 4679.
  const OneCycleConfig c = lightlocConfig(50 * 312);
  EXPECT_NEAR(oneCycleLr(c, 4679), 5e-3, 1e-18);
  EXPECT_LT(oneCycleLr(c, 4678), 5e-3);
  EXPECT_LT(oneCycleLr(c, 4680), 5e-3);
}

TEST(OneCycleTest, TinySchedulesStayFinite) {
  for (uint64_t total : {1, 2, 3, 4}) {
    const OneCycleConfig c = lightlocConfig(total);
    for (uint64_t s = 0; s < total; ++s) {
      const double lr = oneCycleLr(c, s);
      EXPECT_TRUE(std::isfinite(lr) && lr > 0) << "total " << total << " step " << s << " lr " << lr;
    }
  }
  OneCycleConfig no_warmup = lightlocConfig(10);
  no_warmup.pct_start = 0.0;
  EXPECT_LT(oneCycleLr(no_warmup, 0), 5e-3);
  EXPECT_NEAR(oneCycleLr(no_warmup, 9), 2e-8, 1e-22);
}

TEST(OneCycleTest, BadInputIsAnInputError) {
  OneCycleConfig c = lightlocConfig(1000);
  EXPECT_THROW(oneCycleLr(c, 1000), InputError);
  c.total_steps = 0;
  EXPECT_THROW(oneCycleLr(c, 0), InputError);
  c = lightlocConfig(10);
  c.pct_start = 1.5;
  EXPECT_THROW(validateOneCycle(c), InputError);
  c = lightlocConfig(10);
  c.max_lr = -1;
  EXPECT_THROW(validateOneCycle(c), InputError);
}

}  // namespace
}  // namespace lightloc::ops
