// How a step's work units are split over the ranks: contiguous blocks in rank order, sizes
// differing by at most one, a function of (units, rank, size) only, so every rank computes every
// other rank's share without talking to it.
#pragma once

#include <cstdint>

namespace lightloc::parallel {

// Units [begin, end) of the global order.
struct Share {
  uint64_t begin = 0, end = 0;
  uint64_t size() const { return end - begin; }
  bool contains(uint64_t unit) const { return unit >= begin && unit < end; }
};

// Rank `rank`'s block of `units` over `size` ranks: the first (units % size) ranks take one more.
inline Share shareOf(uint64_t units, int rank, int size) {
  const uint64_t n = static_cast<uint64_t>(size), r = static_cast<uint64_t>(rank);
  const uint64_t base = units / n, extra = units % n;
  const uint64_t begin = r * base + (r < extra ? r : extra);
  return {begin, begin + base + (r < extra ? 1 : 0)};
}

}  // namespace lightloc::parallel
