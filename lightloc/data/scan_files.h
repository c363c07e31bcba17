// Readers for the point-file formats of the supported datasets. Each returns the scan in the
// sensor frame as stored (no axis flips: the model layer decides about z), drops and counts
// non-finite points, and throws InputError naming the file for a bad size or an empty scan.
#pragma once

#include "lightloc/data/point_cloud.h"

#include <filesystem>

namespace lightloc::data {

// KITTI velodyne/*.bin: float32 little-endian records (x, y, z, intensity), interleaved.
PointCloud readKittiScan(const std::filesystem::path& file);

// Oxford Radar RobotCar velodyne_left/<ts>.bin: float32 planar [4, N] (all x, all y, all z, all intensity).
PointCloud readOxfordScan(const std::filesystem::path& file);

// NCLT velodyne_sync/<utime>.bin: 8-byte records (uint16 x, y, z; uint8 intensity, laser id),
// metric value = raw * 0.005 - 100 m.
PointCloud readNcltRawScan(const std::filesystem::path& file);

// nuScenes LIDAR_TOP *.pcd.bin: float32 records (x, y, z, intensity, ring index); the ring is dropped.
PointCloud readNuscenesScan(const std::filesystem::path& file);

// PCD v0.7 (DATA ascii or binary) with fields x, y, z and optionally intensity (else 0).
PointCloud readPcdScan(const std::filesystem::path& file);

// PLY (ascii, binary_little_endian or binary_big_endian) vertices with x, y, z and optionally intensity.
PointCloud readPlyScan(const std::filesystem::path& file);

// Dispatches on the extension: .pcd -> readPcdScan, .ply -> readPlyScan, .bin -> readKittiScan.
PointCloud readPointFile(const std::filesystem::path& file);

}  // namespace lightloc::data
