// madvise(MADV_HUGEPAGE) on the interior of a mapped range.
#include "runtime/host_pages.h"

#include "base/error.h"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace lightloc::rt {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
}  // namespace

HugePages parseHugePages(const std::string& value, const std::string& what) {
  if (value.empty() || value == "auto") return HugePages::Auto;
  if (value == "off") return HugePages::Off;
  throw InputError(what + "='" + value + "': expected auto or off");
}

PageRange hugePageInterior(const void* ptr, std::size_t bytes) {
  const auto first = reinterpret_cast<std::uintptr_t>(ptr);
  const std::uintptr_t begin = (first + kHugePage - 1) / kHugePage * kHugePage;
  const std::uintptr_t end = (first + bytes) / kHugePage * kHugePage;
  if (ptr == nullptr || end <= begin) return {};
  return {begin, end};
}

std::size_t adviseHugePages(void* ptr, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const PageRange r = hugePageInterior(ptr, bytes);
  if (r.begin == r.end) return 0;
  // NOLINTNEXTLINE(performance-no-int-to-ptr): the address came from a pointer a line above.
  const bool advised = madvise(reinterpret_cast<void*>(r.begin), r.end - r.begin, MADV_HUGEPAGE) == 0;
  return advised ? r.end - r.begin : 0;
#else
  (void)ptr;
  (void)bytes;
  return 0;
#endif
}

}  // namespace lightloc::rt
