// A street-like synthetic scan for the localizer tests.
#pragma once

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace lightloc::test {

// Ground, two building faces and a few poles (sensor frame), shifted by `offset`; seeded.
std::vector<Eigen::Vector4f> syntheticScan(uint64_t seed, const Eigen::Vector3f& offset, std::size_t points = 3000);

}  // namespace lightloc::test
