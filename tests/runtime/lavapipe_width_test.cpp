// lavapipe's vector width: who decides (the user's LP_NATIVE_VECTOR_WIDTH, then
// LIGHTLOC_LAVAPIPE_WIDTH, then the CPU), and a clear error for a value that is not a width.
#include "runtime/lavapipe_width.h"

#include "base/error.h"

#include <gtest/gtest.h>

namespace lightloc::rt {
namespace {

TEST(LavapipeWidthTest, AutoTakes512OnlyWhereTheCpuHasAvx512) {
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "", true).bits, "512");
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "auto", true).bits, "512");
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "", false).bits, "");
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "auto", false).reason, "auto: the CPU has no AVX-512");
}

TEST(LavapipeWidthTest, TheUsersChoiceWins) {
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "256", true).bits, "256");
  EXPECT_EQ(chooseLavapipeWidth(std::nullopt, "512", false).bits, "512");
  const LavapipeWidth own = chooseLavapipeWidth(std::string("256"), "512", true);
  EXPECT_EQ(own.bits, "256");
  EXPECT_EQ(own.reason, "LP_NATIVE_VECTOR_WIDTH set by the user");
  // An empty LP_NATIVE_VECTOR_WIDTH is as good as unset.
  EXPECT_EQ(chooseLavapipeWidth(std::string(""), "", true).bits, "512");
}

TEST(LavapipeWidthTest, RejectsWhatIsNotAWidth) {
  try {
    chooseLavapipeWidth(std::nullopt, "wide", true);
    FAIL() << "accepted LIGHTLOC_LAVAPIPE_WIDTH=wide";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_LAVAPIPE_WIDTH='wide'"), std::string::npos) << e.what();
  }
  EXPECT_THROW(chooseLavapipeWidth(std::nullopt, "1024", true), InputError);
}

}  // namespace
}  // namespace lightloc::rt
