// The benchmarks' scans: a synthetic LiDAR frame (no data files needed) and KITTI .bin files.
#pragma once

#include <string>
#include <vector>

namespace lightloc::bench {

// A street along x: building blocks on both sides, poles, parked cars; sensor 1.8 m above ground,
// 64 beams over +-22.5 degrees, 2048 azimuths, 120 m range, 2 cm noise. x, y, z per point (about
// 120,000 points), deterministic.
std::vector<float> syntheticFrame();

// x, y, z of a KITTI .bin scan (float32 x, y, z, intensity records); InputError naming the file
// when it is missing, empty or not whole records.
std::vector<float> readKittiXyz(const std::string& path);

}  // namespace lightloc::bench
