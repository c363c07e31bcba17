// Transparent huge pages for device memory that is host memory (lavapipe): 2 MiB pages cut the
// page walks of GEMMs whose operands span hundreds of MiB (docs/environment.md, LIGHTLOC_HUGE_PAGES).
#pragma once

#include <cstddef>
#include <string>

namespace lightloc::rt {

// What LIGHTLOC_HUGE_PAGES (or ContextOptions::huge_pages) asks for.
enum class HugePages { Auto, Off };

// Parses "auto" / "" / "off"; anything else is an InputError naming `what`.
HugePages parseHugePages(const std::string& value, const std::string& what);

// The whole 2 MiB pages inside [ptr, ptr + bytes), the range madvise(MADV_HUGEPAGE) may cover.
struct PageRange {
  std::size_t begin = 0, end = 0;  // addresses; begin == end: none
};
PageRange hugePageInterior(const void* ptr, std::size_t bytes);

// Asks the kernel to back the whole 2 MiB pages inside [ptr, ptr + bytes) with transparent huge
// pages on first touch; returns the bytes advised (0: none). The caller keeps owning the memory; a
// refusal (no THP in the kernel, not anonymous memory) only costs the speed-up.
std::size_t adviseHugePages(void* ptr, std::size_t bytes);

}  // namespace lightloc::rt
