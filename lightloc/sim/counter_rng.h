// Counter-based random numbers: every value is a pure function of (seed, stream, indices), so
// results never depend on the order in which threads draw them and the same seed gives the same
// bytes on every run and thread count.
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace lightloc::data::sim {

// What a random value is for; keeps e.g. the range noise of ray 7 independent of its dropout.
enum class RngStream : uint64_t {
  kRangeNoise = 1,
  kDropout,
  kIntensity,
  kAzimuthPhase,
  kLayout,
  kDriveLayout,
  kFoliage,
  kTraffic,
  kTerrain,
};

// splitmix64 finaliser: a bijective 64-bit mix with full avalanche (Steele et al., 2014).
inline uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A random 64-bit word keyed by the seed, the stream and any number of counters.
inline uint64_t randomBits(uint64_t seed, RngStream stream, std::initializer_list<uint64_t> counters) {
  uint64_t h = mix64(seed ^ mix64(static_cast<uint64_t>(stream)));
  for (uint64_t c : counters) h = mix64(h ^ c);
  return h;
}

// Uniform in [0, 1) from the top 53 bits of a random word.
inline double toUnit(uint64_t bits) { return static_cast<double>(bits >> 11) * 0x1.0p-53; }

// Keyed random source: a value stream for one purpose (e.g. one building), drawn by index.
class CounterRng {
 public:
  CounterRng(uint64_t seed, RngStream stream, std::initializer_list<uint64_t> key)
      : base_(randomBits(seed, stream, key)) {}

  // Uniform in [0, 1) for draw number `i`.
  double unit(uint64_t i) const { return toUnit(mix64(base_ ^ mix64(i))); }
  // Uniform in [lo, hi) for draw number `i`.
  double uniform(uint64_t i, double lo, double hi) const { return lo + (hi - lo) * unit(i); }
  // Standard normal for draw number `i` (Box-Muller on two derived words).
  double normal(uint64_t i) const {
    const double u1 = 1.0 - unit(2 * i + 0x100000000ull);  // (0, 1], safe for log
    const double u2 = unit(2 * i + 0x100000001ull);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // True with probability p for draw number `i`.
  bool chance(uint64_t i, double p) const { return unit(i) < p; }

 private:
  uint64_t base_;
};

}  // namespace lightloc::data::sim
