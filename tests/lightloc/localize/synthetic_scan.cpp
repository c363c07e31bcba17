// A street-like synthetic scan for the localizer tests.
#include "tests/lightloc/localize/synthetic_scan.h"

#include <cmath>
#include <random>

namespace lightloc::test {

std::vector<Eigen::Vector4f> syntheticScan(uint64_t seed, const Eigen::Vector3f& offset, std::size_t points) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector4f> scan;
  for (std::size_t i = 0; i < points; ++i) {
    Eigen::Vector3f p;
    switch (i % 4) {
      case 0:  // ground
        p = {20.0f * u(rng), 20.0f * u(rng), -1.8f + 0.02f * u(rng)};
        break;
      case 1:  // wall at y = 9
        p = {20.0f * u(rng), 9.0f, 3.0f + 4.0f * u(rng)};
        break;
      case 2:  // wall at x = -14
        p = {-14.0f, 9.0f * u(rng), 3.0f + 4.0f * u(rng)};
        break;
      default:  // poles
        p = {4.0f * std::round(2.0f * u(rng)), -5.0f, 1.0f + 2.5f * u(rng)};
        break;
    }
    p += offset;
    scan.emplace_back(p.x(), p.y(), p.z(), 0.5f);
  }
  return scan;
}

}  // namespace lightloc::test
