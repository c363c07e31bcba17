// The huge-page range arithmetic and the knob's parsing (no device).
#include "runtime/host_pages.h"

#include "base/error.h"

#include <gtest/gtest.h>

#include <cstdint>

namespace lightloc::rt {
namespace {

constexpr std::uintptr_t kOneMiB = std::uintptr_t{1} << 20;

const void* at(std::uintptr_t address) {
  return reinterpret_cast<const void*>(address);  // NOLINT(performance-no-int-to-ptr): arithmetic only
}

TEST(HugePageInterior, CoversOnlyWholeAlignedPages) {
  // 1 MiB past a 2 MiB boundary, 9 MiB long: the pages at 2..4 and 4..6 and 6..8 MiB (relative to 0x40000000).
  const std::uintptr_t base = 0x40000000;
  PageRange r = hugePageInterior(at(base + kOneMiB), 9 * kOneMiB);
  EXPECT_EQ(r.begin, base + 2 * kOneMiB);
  EXPECT_EQ(r.end, base + 10 * kOneMiB);
  r = hugePageInterior(at(base), 4 * kOneMiB);  // aligned both ends
  EXPECT_EQ(r.begin, base);
  EXPECT_EQ(r.end, base + 4 * kOneMiB);
}

TEST(HugePageInterior, EmptyWhenNoWholePageFits) {
  const std::uintptr_t base = 0x40000000;
  EXPECT_EQ(hugePageInterior(at(base + kOneMiB), 2 * kOneMiB).begin,
            hugePageInterior(at(base + kOneMiB), 2 * kOneMiB).end);
  EXPECT_EQ(hugePageInterior(at(base), 0).end, 0u);
  EXPECT_EQ(hugePageInterior(nullptr, 64 * kOneMiB).end, 0u);
}

TEST(HugePagesKnob, ParsesAutoAndOffAndNamesTheVariableOtherwise) {
  EXPECT_EQ(parseHugePages("", "LIGHTLOC_HUGE_PAGES"), HugePages::Auto);
  EXPECT_EQ(parseHugePages("auto", "LIGHTLOC_HUGE_PAGES"), HugePages::Auto);
  EXPECT_EQ(parseHugePages("off", "LIGHTLOC_HUGE_PAGES"), HugePages::Off);
  try {
    parseHugePages("always", "LIGHTLOC_HUGE_PAGES");
    FAIL() << "accepted 'always'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("LIGHTLOC_HUGE_PAGES='always'"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lightloc::rt
